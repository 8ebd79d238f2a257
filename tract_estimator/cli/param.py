"""``tract param``: list, get and set a running node's parameters, as ``ros2 param`` would.

``ros2 param`` needs ros2cli, which the PyPI wheels of this environment do not include; this is
the same thing on rclpy's parameter services (``rcl_interfaces`` ListParameters,
GetParameters, SetParameters, which every rclpy and rclcpp node serves). A value given to
``set`` is typed as ``-p name:=value`` types it (:func:`tract_estimator.config.rcl_yaml.
parse_value`): ``0.3`` is a double, ``3`` an integer, ``[1.0, 2.0]`` a list of doubles.

It talks ROS in the environment's ``ROS_DOMAIN_ID`` and ``ROS_AUTOMATIC_DISCOVERY_RANGE``.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import TYPE_CHECKING, Any

from tract_estimator.cli.exit_codes import ExitCode
from tract_estimator.config.rcl_yaml import RclYamlError, parse_value

if TYPE_CHECKING:
    from rclpy.node import Node

SERVICE_TIMEOUT_S = 5.0
"""Longest wait for the node's parameter service to be discovered and to answer [s]."""


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``param`` subcommand."""
    parser = subparsers.add_parser(
        'param', help="list, get or set a running node's parameters (as ros2 param)",
        description="List, get or set the parameters of a running node through its parameter "
                    "services, as `ros2 param list|get|set` does (ros2cli is not installed "
                    "here). Uses the environment's ROS_DOMAIN_ID and "
                    "ROS_AUTOMATIC_DISCOVERY_RANGE.",
        epilog='Examples:\n'
               '  tract param list /tract_estimator\n'
               '  tract param get /tract_estimator road.friction_coefficient\n'
               '  tract param set /tract_estimator road.friction_coefficient 0.3\n'
               'Exit codes: 0 done; 2 a value refused, an unknown parameter or a bad value; '
               '1 no answer from the node.',
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('action', choices=('list', 'get', 'set'))
    parser.add_argument('node', metavar='NODE',
                        help='fully-qualified node name, e.g. /tract_estimator or /car1/tract_'
                             'estimator (a name without a leading / is taken from the root)')
    parser.add_argument('name', metavar='NAME', nargs='?', help='parameter name (get, set)')
    parser.add_argument('value', metavar='VALUE', nargs='?',
                        help='new value (set), typed as -p name:=value types it')
    parser.add_argument('--timeout', type=float, default=SERVICE_TIMEOUT_S, metavar='S',
                        help=f'longest wait for the node [s] (default {SERVICE_TIMEOUT_S:g})')
    parser.set_defaults(handler=run)


def _fail(message: str, code: ExitCode) -> int:
    print(f'tract param: {message}', file=sys.stderr)
    return int(code)


def run(arguments: argparse.Namespace) -> int:
    """Do the action; print the result on standard output, problems on standard error."""
    action, name, value = arguments.action, arguments.name, arguments.value
    if action == 'list' and (name or value):
        return _fail('list takes only NODE', ExitCode.BAD_INPUT)
    if action == 'get' and (not name or value is not None):
        return _fail('get takes NODE NAME', ExitCode.BAD_INPUT)
    if action == 'set' and (not name or value is None):
        return _fail('set takes NODE NAME VALUE', ExitCode.BAD_INPUT)
    typed: object = None
    if action == 'set':
        try:
            typed = parse_value(value)
        except RclYamlError as err:
            return _fail(f'VALUE {err}', ExitCode.BAD_INPUT)
        if typed == []:
            return _fail('VALUE []: an empty list has no type (rcl leaves such a parameter '
                         'unset)', ExitCode.BAD_INPUT)
    node_name = arguments.node if arguments.node.startswith('/') else f'/{arguments.node}'
    return _with_node(lambda client: _act(client, action, node_name, name, typed,
                                          arguments.timeout))


def _with_node(work: Any) -> int:
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        client = rclpy.create_node(f'tract_param_{id(context):x}', context=context,
                                   start_parameter_services=False)
        try:
            return int(work(client))
        finally:
            client.destroy_node()
    finally:
        context.try_shutdown()


def _call(client: Node, service_type: Any, service: str, request: Any, timeout_s: float
          ) -> Any | None:
    """The response of ``service``, or None when it does not answer within ``timeout_s``."""
    from rclpy.executors import SingleThreadedExecutor

    caller = client.create_client(service_type, service)
    try:
        deadline = time.monotonic() + timeout_s
        if not caller.wait_for_service(timeout_sec=timeout_s):
            return None
        future = caller.call_async(request)
        executor = SingleThreadedExecutor(context=client.context)
        executor.add_node(client)
        try:
            while not future.done() and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
        finally:
            executor.shutdown()
        return future.result() if future.done() else None
    finally:
        client.destroy_client(caller)


def _act(client: Node, action: str, node_name: str, name: str | None, value: object,
         timeout_s: float) -> int:
    from rcl_interfaces.msg import ParameterType
    from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters
    from rclpy.parameter import Parameter, parameter_value_to_python

    no_answer = (f'no answer from {node_name} within {timeout_s:g} s (is it running, in this '
                 'ROS_DOMAIN_ID and discovery range?)')
    if action == 'list':
        listed = _call(client, ListParameters, f'{node_name}/list_parameters',
                       ListParameters.Request(depth=0), timeout_s)
        if listed is None:
            return _fail(no_answer, ExitCode.FAILED)
        for parameter_name in sorted(listed.result.names):
            print(parameter_name)
        return int(ExitCode.OK)
    assert name is not None
    if action == 'get':
        got = _call(client, GetParameters, f'{node_name}/get_parameters',
                    GetParameters.Request(names=[name]), timeout_s)
        if got is None:
            return _fail(no_answer, ExitCode.FAILED)
        # rclpy answers nothing for an undeclared name, rclcpp a NOT_SET value.
        if not got.values or got.values[0].type == ParameterType.PARAMETER_NOT_SET:
            return _fail(f'{name}: not a parameter of {node_name}', ExitCode.BAD_INPUT)
        parameter_value = got.values[0]
        type_name = Parameter.Type(parameter_value.type).name.lower()
        print(f'{name} = {parameter_value_to_python(parameter_value)!r} ({type_name})')
        return int(ExitCode.OK)
    request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    answer = _call(client, SetParameters, f'{node_name}/set_parameters', request, timeout_s)
    if answer is None:
        return _fail(no_answer, ExitCode.FAILED)
    [result] = answer.results
    if not result.successful:
        return _fail(f'{name} = {value!r} refused by {node_name}: {result.reason}',
                     ExitCode.BAD_INPUT)
    print(f'{name} = {value!r}: set')
    return int(ExitCode.OK)

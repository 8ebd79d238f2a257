"""Entry point of the ``tract`` command.

Each subcommand lives in its own module exposing ``register(subparsers)``, which adds its parser
and sets ``handler``, a function taking the parsed arguments and returning the exit code. An
error of :data:`~tract_estimator.cli.exit_codes.EXIT_CODES` that a handler lets through is
printed as one line and exits with the table's code, as the handlers' own reports do.
``tract node`` and ``tract can-bridge`` are the exceptions: everything after them goes to the
node's own main untouched (``--ros-args ...``), so they are only listed here.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
from collections.abc import Sequence

from tract_estimator.cli.exit_codes import HANDLED_ERRORS, ExitCode, exit_code
from tract_estimator.ros import stop_signals

SUBCOMMAND_MODULES = (
    'tract_estimator.cli.limits',
    'tract_estimator.cli.sim',
    'tract_estimator.cli.replay',
    'tract_estimator.cli.repair',
    'tract_estimator.cli.fleet',
    'tract_estimator.cli.import_can',
    'tract_estimator.cli.prototype',
    'tract_estimator.cli.param',
)
"""Modules that each register one subcommand, in the order ``--help`` lists them (``node``
comes after ``replay``)."""

NODE_HELP = ('the estimator node itself, as tract_estimator_node: tract node [--executor '
             'single|multi] --ros-args --params-file FILE ... (tract node --help)')


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand registered."""
    parser = argparse.ArgumentParser(
        prog='tract',
        description='Traction estimation for ROS 2: vehicle limits, the estimator node, '
                    'bag replay and closed-loop prototyping. All commands read the same ROS '
                    'parameter file (see config/).')
    subparsers = parser.add_subparsers(dest='command', metavar='COMMAND', required=True)
    for module_name in SUBCOMMAND_MODULES:
        importlib.import_module(module_name).register(subparsers)
        if module_name.endswith('.replay'):
            subparsers.add_parser('node', help=NODE_HELP, add_help=False)
    return parser


def _print_library_warnings(command: str) -> None:
    """Print the library's warnings (a bag read by a linear scan, ...) as one line each."""
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter(f'tract {command}: warning: %(message)s'))
    library = logging.getLogger('tract_estimator')
    library.handlers = [handler]
    library.setLevel(logging.WARNING)
    library.propagate = False


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``tract`` with ``argv`` (the process arguments when None); return the exit code.

    A SIGINT or SIGTERM that a subcommand does not handle itself ends it with one line and
    exit code 130.
    """
    arguments = list(sys.argv[1:] if argv is None else argv)
    # `tract node` and `tract can-bridge` hand everything after them to rclpy untouched.
    if arguments[:1] == ['node']:
        stop_signals.rename('tract node', 0)
        from tract_estimator.ros.node import main as node_main

        return node_main(['tract node', *arguments[1:]])
    if arguments[:1] == ['can-bridge']:
        stop_signals.rename('tract can-bridge', 0)
        from tract_estimator.ros.can_bridge import main as bridge_main

        return bridge_main(['tract_can_bridge', *arguments[1:]])
    parser = build_parser()
    stop_signals.running()
    command = arguments[0] if arguments else ''
    try:
        parsed = parser.parse_args(arguments)
        command = parsed.command
        _print_library_warnings(command)
        return int(parsed.handler(parsed))
    except BrokenPipeError:
        # The reader of our output went away (`tract limits | head`): not an error of ours.
        # Point stdout at /dev/null so the interpreter's final flush does not fail again.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return int(ExitCode.OK)
    except KeyboardInterrupt:
        received = stop_signals.received()
        how = f'stopped by {received.name}' if received else 'interrupted'
        print(f'tract {command}: {how}', file=sys.stderr)
        return int(ExitCode.INTERRUPTED)
    except HANDLED_ERRORS as err:
        print(f'tract {command}: {err}', file=sys.stderr)
        return int(exit_code(err))


if __name__ == '__main__':
    stop_signals.install('tract', ExitCode.INTERRUPTED)
    sys.exit(main())

"""Entry point of the ``tract`` command.

Each subcommand lives in its own module exposing ``register(subparsers)``, which adds its parser
and sets ``handler``, a function taking the parsed arguments and returning the exit code. An
error of :data:`~tract_estimator.cli.exit_codes.EXIT_CODES` that a handler lets through is
printed as one line and exits with the table's code, as the handlers' own reports do.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from tract_estimator.cli.exit_codes import HANDLED_ERRORS, ExitCode, exit_code

SUBCOMMAND_MODULES = (
    'tract_estimator.cli.limits',
    'tract_estimator.cli.sim',
    'tract_estimator.cli.replay',
    'tract_estimator.cli.import_can',
    'tract_estimator.cli.prototype',
)
"""Modules that each register one subcommand, in the order ``--help`` lists them."""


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
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``tract`` with ``argv`` (the process arguments when None); return the exit code."""
    arguments = list(sys.argv[1:] if argv is None else argv)
    # `tract node` and `tract can-bridge` hand everything after them to rclpy untouched.
    if arguments[:1] == ['node']:
        from tract_estimator.ros.node import main as node_main

        return node_main(['tract_estimator_node', *arguments[1:]])
    if arguments[:1] == ['can-bridge']:
        from tract_estimator.ros.can_bridge import main as bridge_main

        return bridge_main(['tract_can_bridge', *arguments[1:]])
    parser = build_parser()
    parsed = parser.parse_args(arguments)
    handler = parsed.handler
    try:
        return int(handler(parsed))
    except BrokenPipeError:
        # The reader of our output went away (`tract limits | head`): not an error of ours.
        # Point stdout at /dev/null so the interpreter's final flush does not fail again.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return int(ExitCode.OK)
    except KeyboardInterrupt:
        print(f'tract {parsed.command}: interrupted', file=sys.stderr)
        return int(ExitCode.INTERRUPTED)
    except HANDLED_ERRORS as err:
        print(f'tract {parsed.command}: {err}', file=sys.stderr)
        return int(exit_code(err))


if __name__ == '__main__':
    sys.exit(main())

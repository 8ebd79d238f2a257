"""``tract replay``: run the estimator over a recorded bag, offline, and write a bag of results."""

from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path
from types import FrameType
from typing import Any

from tract_estimator.cli.progress import ProgressBar
from tract_estimator.io.errors import BagError, ParameterFileError
from tract_estimator.io.params_file import load_params
from tract_estimator.replay.analysis import ReplayLog
from tract_estimator.replay.offline import ReplaySettings, replay_offline

EXIT_OK = 0
EXIT_ERROR = 2
EXIT_INTERRUPTED = 130


def register(subparsers: Any) -> None:
    """Add the ``replay`` subcommand."""
    parser = subparsers.add_parser(
        'replay', help='run the estimator over a recorded bag (offline)',
        description='Replay BAG (an MCAP file or a rosbag2 directory holding engine_torque, '
                    'gear and wheel_speeds) through the same estimator as the node, in log-time '
                    'order and as fast as possible, and write OUT: every input message copied '
                    'through plus wheel_loads, traction_state and torque_cap, one set per '
                    'wheel_speeds message. Prints a summary; with truth topics (bags made by '
                    '`tract sim`) also the load error against the truth.')
    parser.add_argument('bag', type=Path, metavar='BAG', help='input .mcap file or bag directory')
    parser.add_argument('--params', type=Path, required=True, metavar='FILE',
                        help='ROS parameter file of the vehicle (the one the node is given)')
    parser.add_argument('--out', type=Path, required=True, metavar='OUT.mcap',
                        help='output bag (MCAP, rosbag2 compatible)')
    parser.add_argument('--namespace', metavar='NS',
                        help='namespace of the inputs when the bag holds several (e.g. /car1)')
    parser.add_argument('--csv', type=Path, metavar='DIR',
                        help='also write one CSV per topic into DIR')
    parser.add_argument('--plot', type=Path, metavar='PNG',
                        help='also draw speed, forces, margin, loads and torque into PNG')
    parser.add_argument('--json', action='store_true',
                        help='print the summary as one JSON object instead of text')
    parser.set_defaults(handler=run)


def run(arguments: argparse.Namespace) -> int:
    """Run the replay; 0 on success, 2 on a bad bag or parameter file, 130 when interrupted."""
    try:
        params = load_params(arguments.params)
    except ParameterFileError as err:
        print(f'tract replay: {err}', file=sys.stderr)
        return EXIT_ERROR
    stop_requested = False

    def request_stop(signum: int, frame: FrameType | None) -> None:
        nonlocal stop_requested
        stop_requested = True

    log = ReplayLog()
    progress = ProgressBar('replay')
    previous = signal.signal(signal.SIGINT, request_stop)
    try:
        summary = replay_offline(
            arguments.bag, params, arguments.out,
            settings=ReplaySettings(namespace=arguments.namespace), log=log, progress=progress,
            should_stop=lambda: stop_requested)
    except BagError as err:
        progress.close()
        print(f'tract replay: {err}', file=sys.stderr)
        return EXIT_ERROR
    finally:
        signal.signal(signal.SIGINT, previous)
    progress.close()
    if arguments.csv is not None:
        log.write_csv(arguments.csv)
    if arguments.plot is not None:
        from tract_estimator.replay.plot import plot_replay  # matplotlib loads slowly: only here

        plot_replay(log, arguments.plot, title=str(arguments.bag))
    if arguments.json:
        print(json.dumps(summary.as_dict(), indent=2))
    else:
        print(summary.format_text())
    if summary.interrupted:
        print(f'tract replay: interrupted; {arguments.out} holds what was replayed so far',
              file=sys.stderr)
        return EXIT_INTERRUPTED
    return EXIT_OK

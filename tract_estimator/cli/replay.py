"""``tract replay``: run the estimator over a recorded bag and write a bag of results.

Offline (the default) the estimator runs in this process; with ``--live`` the bag is played
over DDS through the real node process, in lock-step (see ``docs/replay.md``).
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path
from types import FrameType
from typing import Any

from tract_estimator.bag.errors import BagError, OutputError
from tract_estimator.bag.output import OutputSet
from tract_estimator.cli.exit_codes import HANDLED_ERRORS, ExitCode, exit_code
from tract_estimator.cli.progress import ProgressBar
from tract_estimator.config.errors import ParameterFileError
from tract_estimator.config.estimator_settings import load_settings
from tract_estimator.config.inputs import load_inputs
from tract_estimator.config.params_file import load_params
from tract_estimator.core.model import VehicleModel
from tract_estimator.replay.offline import ReplaySettings, replay_offline
from tract_estimator.replay.summary import DEFAULT_SLIP_THRESHOLD, ReplaySummary, SummarySettings
from tract_estimator.replay.tables import ReplayLog
from tract_estimator.replay.topic_matching import parse_remaps


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``replay`` subcommand."""
    parser = subparsers.add_parser(
        'replay', help='run the estimator over a recorded bag (offline, or --live)',
        description='Replay BAG (an MCAP file or a rosbag2 directory holding engine_torque, '
                    'gear and wheel_speeds) through the same estimator as the node, in log-time '
                    'order and as fast as possible, and write OUT: every input message copied '
                    'through plus wheel_loads, traction_state and torque_cap, one set per '
                    'wheel_speeds message. Prints a summary; with truth topics (bags made by '
                    '`tract sim`) also the load error against the truth. The estimator.* '
                    'parameters of FILE apply as they do to the node. With --live the real '
                    'node runs as a separate process (use_sim_time, the bag namespace) and the '
                    'bag is played to it over DDS with /clock, one wheel_speeds message at a '
                    'time, waiting for its answer; ROS_DOMAIN_ID and '
                    'ROS_AUTOMATIC_DISCOVERY_RANGE are taken from the environment (set '
                    'ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST to keep the traffic on this '
                    'machine). The inputs are found by the topics and types of the file\'s '
                    'inputs.* (default: engine_torque, gear and wheel_speeds in the '
                    'tract_estimator_msgs types; sensor_msgs/JointState and std_msgs scalars are '
                    'converted as the node converts them) after the --remap rules.')
    parser.add_argument('bag', type=Path, metavar='BAG', help='input .mcap file or bag directory')
    parser.add_argument('--params', type=Path, required=True, metavar='FILE',
                        help='ROS parameter file of the vehicle (the one the node is given)')
    parser.add_argument('--out', type=Path, required=True, metavar='OUT.mcap',
                        help='output bag (MCAP, rosbag2 compatible)')
    parser.add_argument('--namespace', metavar='NS',
                        help='namespace of the inputs when the bag holds several (e.g. /car1)')
    parser.add_argument('--remap', action='append', default=[], metavar='FROM:=TO',
                        help='play the bag\'s topic FROM as TO, as ros2 bag play --remap does '
                             '(repeatable; relative names are in the root namespace), e.g. '
                             '/vehicle/engine/torque_actual:=engine_torque')
    parser.add_argument('--csv', type=Path, metavar='DIR',
                        help='also write one CSV per topic into DIR')
    parser.add_argument('--plot', type=Path, metavar='PNG',
                        help='also draw speed, forces, margin, loads and torque into PNG')
    parser.add_argument('--json', action='store_true',
                        help='print the summary as one JSON object instead of text')
    parser.add_argument('--slip-threshold', type=float, default=DEFAULT_SLIP_THRESHOLD,
                        metavar='X',
                        help='driven-wheel slip above which the summary counts wheelspin '
                             f'(default {DEFAULT_SLIP_THRESHOLD:g})')
    parser.add_argument('--live', action='store_true',
                        help='run the real node process and play the bag to it over DDS')
    parser.add_argument('--diagnostics', action='store_true',
                        help='with --live: also record the node\'s /diagnostics')
    parser.add_argument('--timeout', type=float, default=10.0, metavar='S',
                        help='with --live: longest wait for the node\'s answer to one '
                             'wheel_speeds message (default 10 s)')
    parser.set_defaults(handler=run)


PLOT_TYPES = ('.png', '.pdf', '.svg', '.jpg', '.jpeg', '.tif', '.tiff', '.webp', '.eps', '.ps')
"""Image types ``--plot`` writes (matplotlib's Agg back end), by file name ending."""


def _check_outputs(arguments: argparse.Namespace, output_set: OutputSet) -> None:
    """Refuse or prepare every output before the replay starts (directories are created)."""
    output_set.check(arguments.out)
    if arguments.plot is not None:
        if arguments.plot.suffix.lower() not in PLOT_TYPES:
            raise OutputError(f'{arguments.plot}: --plot writes an image; name it .png, .pdf '
                              'or .svg (also: ' + ', '.join(PLOT_TYPES[3:]) + ')')
        output_set.check(arguments.plot)
    if arguments.csv is not None:
        output_set.check_directory(arguments.csv)


def run(arguments: argparse.Namespace) -> int:
    """Run the replay; the exit code of :mod:`~tract_estimator.cli.exit_codes`.

    OUT, the CSV files and the plot are renamed into place together once all are written: a
    run that fails leaves none of them (and existing files of those names untouched). A run
    stopped by SIGINT or SIGTERM finishes them with what was replayed so far.
    """
    try:
        params = load_params(arguments.params)
        estimator_settings = load_settings(arguments.params)
        inputs = load_inputs(arguments.params)
    except ParameterFileError as err:
        print(f'tract replay: {err}', file=sys.stderr)
        return exit_code(err)
    try:
        remaps = parse_remaps(arguments.remap)
    except ValueError as err:
        print(f'tract replay: {err}', file=sys.stderr)
        return ExitCode.BAD_INPUT
    if not arguments.live and arguments.diagnostics:
        print('tract replay: --diagnostics needs --live', file=sys.stderr)
        return ExitCode.BAD_INPUT
    try:
        summary_settings = SummarySettings(slip_threshold=arguments.slip_threshold)
    except ValueError as err:
        print(f'tract replay: --slip-threshold: {err}', file=sys.stderr)
        return ExitCode.BAD_INPUT
    stop_requested = False

    def request_stop(signum: int, frame: FrameType | None) -> None:
        nonlocal stop_requested
        stop_requested = True

    # Keep every row only for the CSV and the plot; the summary alone takes constant memory.
    log = ReplayLog() if arguments.csv is not None or arguments.plot is not None else None
    progress = ProgressBar('replay')
    live_text = ''
    live_dict: dict[str, Any] | None = None
    node_exit_code: int | None = 0
    # SIGTERM too, so that `kill` or `timeout` also finish OUT and stop a --live node. Kept
    # until the outputs are renamed, so that a signal during the CSV or plot stops nothing
    # half way.
    previous = signal.signal(signal.SIGINT, request_stop)
    previous_term = signal.signal(signal.SIGTERM, request_stop)
    try:
        with OutputSet(inputs=(arguments.bag, arguments.params)) as output_set:
            _check_outputs(arguments, output_set)
            if arguments.live:
                # rclpy loads only here: an offline replay needs no ROS.
                from tract_estimator.replay.live import LiveSettings, replay_live

                result = replay_live(
                    arguments.bag, arguments.params, arguments.out,
                    settings=LiveSettings(namespace=arguments.namespace,
                                          response_timeout_s=arguments.timeout,
                                          record_diagnostics=arguments.diagnostics),
                    summary_settings=summary_settings, remaps=remaps,
                    log=log, progress=progress, should_stop=lambda: stop_requested,
                    output_set=output_set)
                summary: ReplaySummary = result.summary
                live_text, live_dict = result.live_text(), result.live_dict()
                node_exit_code = result.node_exit_code
            else:
                summary = replay_offline(
                    arguments.bag, params, arguments.out,
                    settings=ReplaySettings(estimator=estimator_settings,
                                            namespace=arguments.namespace,
                                            summary=summary_settings, inputs=inputs,
                                            remaps=remaps),
                    log=log, progress=progress, should_stop=lambda: stop_requested,
                    output_set=output_set)
            progress.close()
            if log is not None and arguments.csv is not None:
                log.write_csv(arguments.csv, output_set=output_set)
            if log is not None and arguments.plot is not None:
                from tract_estimator.replay.plot import plot_replay  # matplotlib loads slowly

                plot_replay(log, arguments.plot, title=str(arguments.bag),
                            params_file=str(arguments.params), live=arguments.live,
                            driven_wheels=VehicleModel.from_params(params).driven_wheels,
                            slip_threshold=summary_settings.slip_threshold,
                            output_set=output_set)
    except HANDLED_ERRORS as err:
        progress.close()
        message = str(err)
        if isinstance(err, BagError) and not isinstance(err, OutputError) and (
                str(arguments.bag) not in message):
            message = f'{arguments.bag}: {message}'  # e.g. a message's error, by topic only
        print(f'tract replay: {message}', file=sys.stderr)
        return exit_code(err)
    finally:
        signal.signal(signal.SIGINT, previous)
        signal.signal(signal.SIGTERM, previous_term)
    if arguments.json:
        document = summary.as_dict()
        if live_dict is not None:
            document['live'] = live_dict
        print(json.dumps(document, indent=2))
    else:
        print(summary.format_text())
        if live_text:
            print(live_text)
    if summary.interrupted:
        print(f'tract replay: interrupted; {arguments.out} holds what was replayed so far',
              file=sys.stderr)
        return ExitCode.INTERRUPTED
    if node_exit_code != 0:
        print(f'tract replay: the node exited with code {node_exit_code} when stopped',
              file=sys.stderr)
        return ExitCode.FAILED
    return ExitCode.OK

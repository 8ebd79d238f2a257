"""``tract import-can``: decode a CAN log through a DBC and a signal map into an MCAP bag."""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
from pathlib import Path
from types import FrameType

from tract_estimator.can import (
    LOG_FORMATS,
    ImportInterrupted,
    TireRadius,
    import_can_log,
    load_database,
    load_signal_map,
)
from tract_estimator.cli.exit_codes import HANDLED_ERRORS, ExitCode, exit_code
from tract_estimator.cli.progress import ProgressBar
from tract_estimator.config.errors import ParameterFileError
from tract_estimator.config.params_file import load_params

_PROG = 'tract import-can'


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``import-can`` subcommand."""
    formats = ', '.join(f'{suffix} ({name})' for suffix, name in LOG_FORMATS.items())
    parser = subparsers.add_parser(
        'import-can', help='decode a CAN log (candump, ASC, BLF, TRC) into a bag of inputs',
        description='Read LOG with python-can, decode its frames with the DBC (cantools '
                    'applies its scale and offset), map the signals to the estimator\'s inputs '
                    'with MAP.yaml (docs/inputs.md) and write OUT.mcap holding /engine_torque, '
                    '/gear and /wheel_speeds in tract_estimator_msgs types, each message '
                    'stamped (and logged) at the time of its frame, ready for `tract replay`. '
                    f'Log formats, by suffix: {formats}. Malformed lines, frames not in the '
                    'DBC and frames that do not decode are counted and reported, not fatal. '
                    'OUT.mcap appears only when complete.')
    parser.add_argument('log', type=Path, metavar='LOG', help='the CAN log')
    parser.add_argument('--dbc', type=Path, required=True, metavar='FILE',
                        help='the CAN database (DBC) of the car')
    parser.add_argument('--map', type=Path, required=True, metavar='MAP.yaml',
                        help='which DBC signals are the engine torque, gear and wheel speeds')
    parser.add_argument('--out', type=Path, required=True, metavar='OUT.mcap',
                        help='output bag (MCAP, rosbag2 compatible)')
    parser.add_argument('--params', type=Path, metavar='FILE',
                        help='ROS parameter file of the vehicle: its vehicle.tire_radius_m '
                             'converts wheel speeds in km/h, m/s or mph (unless the map sets '
                             'tire_radius_m)')
    parser.add_argument('--namespace', metavar='NS', default='',
                        help='put the topics under NS (e.g. /car1)')
    parser.add_argument('--json', action='store_true',
                        help='print the summary as one JSON object instead of text')
    parser.set_defaults(handler=run)


def _error(message: str, code: ExitCode = ExitCode.BAD_INPUT) -> int:
    print(f'{_PROG}: {message}', file=sys.stderr)
    return code


def _overwrites_an_input(arguments: argparse.Namespace) -> Path | None:
    out: Path = arguments.out
    sources: tuple[Path | None, ...] = (arguments.log, arguments.dbc, arguments.map,
                                        arguments.params)
    for source in sources:
        if source is not None and out.exists() and source.exists() and os.path.samefile(
                source, out):
            return source
    return None


def run(arguments: argparse.Namespace) -> int:
    """Run the import; 0 on success, 2 on bad input, 130 when interrupted (nothing written)."""
    overwritten = _overwrites_an_input(arguments)
    if overwritten is not None:
        return _error(f'{arguments.out}: --out would overwrite the input {overwritten}')
    vehicle_radius: TireRadius | None = None
    if arguments.params is not None:
        try:
            params = load_params(arguments.params)
        except ParameterFileError as err:
            return _error(str(err), exit_code(err))
        vehicle_radius = TireRadius(params.vehicle.tire_radius_m,
                                    f'vehicle.tire_radius_m of {arguments.params}')
    stop_requested = False

    def request_stop(signum: int, frame: FrameType | None) -> None:
        nonlocal stop_requested
        stop_requested = True

    progress = ProgressBar('import-can')
    previous = signal.signal(signal.SIGINT, request_stop)
    previous_term = signal.signal(signal.SIGTERM, request_stop)
    try:
        database = load_database(arguments.dbc)
        signal_map = load_signal_map(arguments.map, database, database_name=str(arguments.dbc),
                                     vehicle_tire_radius=vehicle_radius)
        summary = import_can_log(arguments.log, signal_map=signal_map, database=database,
                                 out_path=arguments.out, namespace=arguments.namespace,
                                 progress=progress, should_stop=lambda: stop_requested)
    except ImportInterrupted:
        progress.close()
        print(f'{_PROG}: interrupted; {arguments.out} was not written', file=sys.stderr)
        return ExitCode.INTERRUPTED
    except HANDLED_ERRORS as err:
        progress.close()
        return _error(str(err), exit_code(err))
    finally:
        signal.signal(signal.SIGINT, previous)
        signal.signal(signal.SIGTERM, previous_term)
    progress.close()
    if arguments.json:
        print(json.dumps(summary.as_dict(), indent=2))
    else:
        print(summary.format_text())
    for warning in summary.warnings():
        print(f'{_PROG}: warning: {warning}', file=sys.stderr)
    return ExitCode.OK

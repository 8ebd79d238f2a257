"""``tract fleet``: replay many bags on Dask workers into a bag table and an events table."""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path
from types import FrameType
from typing import Any

from tract_estimator.cli.exit_codes import HANDLED_ERRORS, ExitCode, exit_code
from tract_estimator.cli.progress import ProgressBar
from tract_estimator.config.estimator_settings import load_settings
from tract_estimator.config.inputs import load_inputs
from tract_estimator.config.params_file import load_params
from tract_estimator.fleet.storage import is_url, local_copy
from tract_estimator.fleet.task import one_line
from tract_estimator.replay.summary import DEFAULT_SLIP_THRESHOLD, SummarySettings
from tract_estimator.replay.topic_matching import parse_remaps


def register(subparsers: Any) -> None:
    """Add the ``fleet`` subcommand."""
    parser = subparsers.add_parser(
        'fleet', help='replay many bags on Dask workers into tables (Parquet, CSV)',
        description='Replay every bag named by BAG_OR_DIR_OR_GLOB (a bag file, a rosbag2 '
                    'folder, a folder searched for bags, a glob; local paths or fsspec URLs) '
                    'with the parameter file FILE, or every row of a manifest (CSV or YAML '
                    'with the columns bag and params, more allowed; relative paths from the '
                    "manifest's folder), each as `tract replay` would, one Dask task per bag. "
                    'Writes DIR/bags.parquet and DIR/bags.csv (one row per bag: counts, '
                    'margin, time over the limit, cap, slip, friction, load error, or the '
                    'error), DIR/events.parquet and DIR/events.csv (every episode over the '
                    'limit, of wheelspin, of a friction drop) and DIR/overview.html, and '
                    'prints a summary. By default an embedded cluster runs one worker process '
                    'per core on 127.0.0.1; --scheduler joins a running one. Exit 0 when '
                    'every bag was replayed, 2 when some were not (their rows say why) or '
                    'for bad arguments, 1 when the cluster cannot be reached, 130 after '
                    'Ctrl-C (the tables hold what finished; --resume goes on).')
    parser.add_argument('bags', nargs='*', metavar='BAG_OR_DIR_OR_GLOB',
                        help='bags, folders of bags or globs (quote globs: "runs/**/*.mcap")')
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument('--params', metavar='FILE',
                        help='ROS parameter file of the vehicle, for every bag')
    source.add_argument('--manifest', metavar='FILE',
                        help='CSV or YAML manifest: bag, params (and vehicle, tags, ...) per bag')
    parser.add_argument('--out', type=Path, required=True, metavar='DIR',
                        help='folder of the tables and the overview (created)')
    parser.add_argument('--workers', type=int, metavar='N',
                        help='worker processes of the embedded cluster (default: one per core)')
    parser.add_argument('--scheduler', metavar='ADDRESS',
                        help='run on the Dask cluster of this scheduler (tcp://host:8786)')
    parser.add_argument('--resume', action='store_true',
                        help='skip the bags DIR already holds without error; keep their rows')
    parser.add_argument('--out-dir', type=Path, metavar='BAGS_DIR',
                        help='also write each replay\'s output bag under BAGS_DIR (the bag '
                             'path mirrored, .mcap)')
    parser.add_argument('--namespace', metavar='NS',
                        help='namespace of the inputs in every bag, when bags hold several')
    parser.add_argument('--remap', action='append', default=[], metavar='FROM:=TO',
                        help="play each bag's topic FROM as TO, as tract replay --remap "
                             '(repeatable); the inputs\' topics and types come from each '
                             "parameter file's inputs.*")
    parser.add_argument('--slip-threshold', type=float, default=DEFAULT_SLIP_THRESHOLD,
                        metavar='X', help='driven-wheel slip above which the summaries count '
                                          f'wheelspin (default {DEFAULT_SLIP_THRESHOLD:g})')
    parser.set_defaults(handler=run)


def _refused(arguments: argparse.Namespace) -> str:
    """What is wrong with the arguments themselves; '' when nothing."""
    if arguments.params is not None and not arguments.bags:
        return 'name at least one BAG_OR_DIR_OR_GLOB with --params'
    if arguments.manifest is not None and arguments.bags:
        return 'give the bags either on the command line (with --params) or in --manifest'
    if arguments.workers is not None and arguments.workers < 1:
        return f'--workers {arguments.workers}: must be at least 1'
    if arguments.workers is not None and arguments.scheduler is not None:
        return '--workers is for the embedded cluster; a --scheduler cluster has its own'
    for name in ('out', 'out_dir'):
        value = getattr(arguments, name)
        if value is not None and is_url(str(value)):
            return f'--{name.replace("_", "-")} {value}: must be a local folder'
        if value is not None and value.exists() and not value.is_dir():
            return f'--{name.replace("_", "-")} {value}: is a file, not a folder'
    return ''


def run(arguments: argparse.Namespace) -> int:
    """Run the fleet and print its summary; the exit code.

    0 if every bag replayed, 2 if some did not or for bad input, 130 if interrupted, 1 if the
    cluster cannot be reached.
    """
    from tract_estimator.fleet.overview import write_overview
    from tract_estimator.fleet.report import bags_text, format_text
    from tract_estimator.fleet.run import FleetSettings, run_fleet
    from tract_estimator.fleet.sources import jobs_from_arguments, jobs_from_manifest
    from tract_estimator.fleet.tables import RESERVED_NAMES

    problem = _refused(arguments)
    if problem:
        print(f'tract fleet: {problem}', file=sys.stderr)
        return ExitCode.BAD_INPUT
    try:
        summary_settings = SummarySettings(slip_threshold=arguments.slip_threshold)
    except ValueError as err:
        print(f'tract fleet: --slip-threshold: {err}', file=sys.stderr)
        return ExitCode.BAD_INPUT
    try:
        remaps = parse_remaps(arguments.remap)
    except ValueError as err:
        print(f'tract fleet: {err}', file=sys.stderr)
        return ExitCode.BAD_INPUT
    try:
        if arguments.params is not None:
            # One parameter file for every bag: refuse a bad one at once, as tract replay does.
            with local_copy(arguments.params) as local:
                load_params(local)
                load_settings(local)
                load_inputs(local)
            jobs = jobs_from_arguments(arguments.bags, arguments.params)
        else:
            jobs = jobs_from_manifest(arguments.manifest, reserved=RESERVED_NAMES)
    except HANDLED_ERRORS as err:
        print(f'tract fleet: {one_line(str(err))}', file=sys.stderr)
        return exit_code(err)
    except OSError as err:
        print(f'tract fleet: {arguments.params}: {err.strerror or err}', file=sys.stderr)
        return ExitCode.BAD_INPUT
    settings = FleetSettings(out_dir=arguments.out, bags_out_dir=arguments.out_dir,
                             workers=arguments.workers, scheduler=arguments.scheduler,
                             resume=arguments.resume, namespace=arguments.namespace,
                             summary=summary_settings, remaps=remaps)
    stop_requested = False

    def request_stop(signum: int, frame: FrameType | None) -> None:
        nonlocal stop_requested
        stop_requested = True

    progress = ProgressBar('fleet')
    previous = signal.signal(signal.SIGINT, request_stop)
    previous_term = signal.signal(signal.SIGTERM, request_stop)
    try:
        result = run_fleet(jobs, settings, progress=progress,
                           should_stop=lambda: stop_requested)
    except HANDLED_ERRORS as err:
        progress.close()
        print(f'tract fleet: {one_line(str(err))}', file=sys.stderr)
        return exit_code(err)
    finally:
        signal.signal(signal.SIGINT, previous)
        signal.signal(signal.SIGTERM, previous_term)
    progress.close()
    overview = write_overview(result, settings)
    print(format_text(result, settings, overview=overview))
    if result.interrupted:
        print(f'tract fleet: interrupted; the tables in {arguments.out} hold the '
              f'{bags_text(result.finished)} that finished (--resume goes on)', file=sys.stderr)
        return ExitCode.INTERRUPTED
    errors = sum(1 for error in result.bags.column('error').to_pylist() if error)
    return ExitCode.BAD_INPUT if errors else ExitCode.OK

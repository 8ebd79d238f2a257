"""``tract sim``: simulate the scenarios and write their bags (what ``make bags`` runs)."""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from tract_estimator.bag.errors import BagError
from tract_estimator.cli.exit_codes import ExitCode, exit_code
from tract_estimator.cli.progress import ProgressBar
from tract_estimator.config.errors import ParameterFileError
from tract_estimator.config.params_file import load_params
from tract_estimator.replay.golden import expectation, write_expectation
from tract_estimator.replay.offline import replay_offline
from tract_estimator.sim.record import record_scenario
from tract_estimator.sim.scenarios import SCENARIOS, Scenario, scenario


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``sim`` subcommand."""
    parser = subparsers.add_parser(
        'sim', help='simulate scenarios into MCAP bags with ground truth',
        description='Simulate named scenarios (see --list) with a longitudinal vehicle model '
                    '(magic-formula tires, wheel and driveline dynamics, differentials) and '
                    'write each as OUT_DIR/<name>.mcap: the three inputs plus truth/wheel_loads '
                    'and truth/traction_state. Bags are byte-for-byte reproducible.')
    parser.add_argument('names', nargs='*', metavar='NAME', help='scenarios to simulate')
    parser.add_argument('--all', action='store_true', help='simulate every scenario')
    parser.add_argument('--list', action='store_true', help='list the scenarios and exit')
    parser.add_argument('--out-dir', type=Path, default=Path('bags'), metavar='DIR',
                        help='where to write the bags (default: bags)')
    parser.add_argument('--root', type=Path, default=Path('.'), metavar='DIR',
                        help='directory the scenario parameter paths are relative to '
                             '(default: the current directory, the repository root)')
    parser.add_argument('--namespace', default='', metavar='NS',
                        help='record the topics under this namespace (default: root)')
    parser.add_argument('--update-expected', action='store_true',
                        help='also replay each bag with its parameter file and write '
                             'OUT_DIR/<name>.expected.json, the change-detection numbers')
    parser.set_defaults(handler=run)


def _selected(arguments: argparse.Namespace) -> list[Scenario]:
    if arguments.all:
        return list(SCENARIOS)
    return [scenario(name) for name in arguments.names]


def run(arguments: argparse.Namespace) -> int:
    """Simulate the chosen scenarios; 0 on success, 2 on an error."""
    if arguments.list:
        for candidate in SCENARIOS:
            print(f'{candidate.name:<20} {candidate.description}')
        return ExitCode.OK
    try:
        chosen = _selected(arguments)
    except KeyError as err:
        print(f'tract sim: {err.args[0]}', file=sys.stderr)
        return ExitCode.BAD_INPUT
    if not chosen:
        print('tract sim: name scenarios, or give --all (see --list)', file=sys.stderr)
        return ExitCode.BAD_INPUT
    for item in chosen:
        out = arguments.out_dir / f'{item.name}.mcap'
        progress = ProgressBar(f'sim {item.name}')
        try:
            result = record_scenario(item, out, root=arguments.root,
                                     namespace=arguments.namespace, progress=progress)
            progress.close()
            print(f'{out}: {result.messages} messages, {result.duration_s:g} s')
            if arguments.update_expected:
                params = load_params(arguments.root / item.params)
                with tempfile.TemporaryDirectory() as scratch:
                    summary = replay_offline(out, params, Path(scratch) / 'replayed.mcap')
                expected = arguments.out_dir / f'{item.name}.expected.json'
                write_expectation(expected, expectation(summary, scenario=item.name,
                                                        params=item.params))
                print(f'{expected}: updated')
        except (ParameterFileError, BagError) as err:
            progress.close()
            print(f'tract sim: {err}', file=sys.stderr)
            return exit_code(err)
    return ExitCode.OK

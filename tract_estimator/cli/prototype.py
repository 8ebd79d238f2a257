"""``tract prototype``: closed-loop traction-control prototyping on a simulated car."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tract_estimator.cli.exit_codes import HANDLED_ERRORS, ExitCode, exit_code
from tract_estimator.cli.progress import ProgressBar
from tract_estimator.prototype.controllers import (
    BUILTIN_CONTROLLERS,
    ControllerFactory,
    load_controller,
)
from tract_estimator.prototype.metrics import format_table, ideal_launch, metrics_json
from tract_estimator.prototype.scenarios import PROTOTYPE_SCENARIOS, prototype_scenario
from tract_estimator.prototype.session import (
    PrototypeRun,
    load_configuration,
    prototype_run,
    with_duration,
)

ALL = 'all'
DEFAULT_OUT_DIR = Path('out/prototype')


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``prototype`` subcommand."""
    builtins = ', '.join(BUILTIN_CONTROLLERS)
    parser = subparsers.add_parser(
        'prototype', help='closed-loop traction control on a simulated car, estimator in the loop',
        description='Drive a simulated car (see --list) with a traction controller between the '
                    "driver's pedal and the engine, and the estimator in the loop at 100 Hz: "
                    'in process, or with --live the real node in its own process through DDS. '
                    'Prints launch metrics (time and distance to the target speed, driven-wheel '
                    'slip, use of the available traction) and writes a bag and a plot per run '
                    'into OUT_DIR/<scenario>-<controller>.{mcap,png}. See docs/prototype.md.')
    parser.add_argument('--scenario', metavar='NAME', help='scenario to run (see --list)')
    parser.add_argument('--params', type=Path, metavar='FILE',
                        help="ROS parameter file: the vehicle, what the estimator believes "
                             "(road.friction_coefficient) and the controller.* group "
                             "(default: the scenario's file)")
    parser.add_argument('--controller', action='append', metavar='SPEC',
                        help=f'{builtins}, {ALL} (the three), or module.path:ClassName for your '
                             'own (e.g. examples.slip_limiter:SlipLimiter); repeat to compare '
                             f'several (default: {ALL})')
    parser.add_argument('--controller-path', type=Path, default=Path('.'), metavar='DIR',
                        help='folder put first on sys.path to import module.path from '
                             '(default: the current directory)')
    parser.add_argument('--out-dir', type=Path, default=DEFAULT_OUT_DIR, metavar='DIR',
                        help=f'where bags and plots go (default: {DEFAULT_OUT_DIR})')
    parser.add_argument('--live', action='store_true',
                        help='run the estimator node as a separate process and close the loop '
                             'through DDS, lock-step with /clock (sim time)')
    parser.add_argument('--duration', type=float, metavar='S',
                        help="end each run after S simulated seconds (default: the scenario's)")
    parser.add_argument('--no-plot', action='store_true', help='write the bags only')
    parser.add_argument('--json', action='store_true',
                        help='print the metrics as one JSON object instead of a table')
    parser.add_argument('--list', action='store_true', help='list the scenarios and exit')
    parser.set_defaults(handler=run)


def _controllers(specs: list[str] | None,
                 search_path: Path) -> list[tuple[str, ControllerFactory]]:
    chosen: list[tuple[str, ControllerFactory]] = []
    for spec in specs or [ALL]:
        if spec == ALL:
            chosen.extend(BUILTIN_CONTROLLERS.items())
        else:
            chosen.append((spec, load_controller(spec, search_path=search_path)))
    return chosen


def _report(outcome: PrototypeRun) -> str:
    written = [str(path) for path in (outcome.bag, outcome.plot) if path is not None]
    lines = [f'{outcome.metrics.controller}: wrote {", ".join(written)}'] if written else []
    agreement = outcome.agreement
    if agreement is not None:
        same = agreement.compared - agreement.mismatches
        lines.append(f'{outcome.metrics.controller}: node outputs identical to the in-process '
                     f'Estimator at {same} of {agreement.compared} instants '
                     f'({agreement.resends} resends)')
    return '\n'.join(lines)


def run(arguments: argparse.Namespace) -> int:
    """Run the chosen controllers; the exit code of :mod:`~tract_estimator.cli.exit_codes`."""
    if arguments.list:
        for candidate in PROTOTYPE_SCENARIOS:
            print(f'{candidate.name:<20} {candidate.description}')
        return ExitCode.OK
    if arguments.scenario is None:
        print('tract prototype: name a scenario with --scenario (see --list)', file=sys.stderr)
        return ExitCode.BAD_INPUT
    if arguments.duration is not None and not arguments.duration > 0.0:
        print(f'tract prototype: --duration {arguments.duration:g}: must be > 0 s',
              file=sys.stderr)
        return ExitCode.BAD_INPUT
    try:
        scenario = with_duration(prototype_scenario(arguments.scenario), arguments.duration)
        configuration = load_configuration(arguments.params or scenario.scenario.params)
        controllers = _controllers(arguments.controller, arguments.controller_path)
    except KeyError as err:
        print(f'tract prototype: {err.args[0]}', file=sys.stderr)
        return ExitCode.BAD_INPUT
    except HANDLED_ERRORS as err:
        print(f'tract prototype: {err}', file=sys.stderr)
        return exit_code(err)
    outcomes: list[PrototypeRun] = []
    for label, factory in controllers:
        progress = ProgressBar(f'{scenario.name} {label}' + (' (live)' if arguments.live
                                                             else ''))
        try:
            outcomes.append(prototype_run(
                scenario, configuration, factory, label=label, live=arguments.live,
                out_dir=arguments.out_dir, plot=not arguments.no_plot, progress=progress))
        except KeyboardInterrupt:
            progress.close()
            print('tract prototype: interrupted', file=sys.stderr)
            return ExitCode.INTERRUPTED
        except HANDLED_ERRORS as err:
            progress.close()
            print(f'tract prototype: {label}: {err}', file=sys.stderr)
            return exit_code(err)
        progress.close()
    try:
        ideal = ideal_launch(scenario, configuration.params)
    except ValueError:
        ideal = None
    metrics = [outcome.metrics for outcome in outcomes]
    if arguments.json:
        print(metrics_json(scenario, metrics, ideal=ideal, live=arguments.live))
    else:
        print(format_table(scenario, configuration.params, metrics,
                           target_slip=configuration.controller.target_slip, ideal=ideal,
                           live=arguments.live))
        print()
        for outcome in outcomes:
            report = _report(outcome)
            if report:
                print(report)
    return ExitCode.OK

"""``tract limits``: steady-state traction limits of a vehicle from its parameter file."""

from __future__ import annotations

import argparse
import json
import sys
from typing import TYPE_CHECKING

from tract_estimator.cli.exit_codes import ExitCode, exit_code
from tract_estimator.config.params_file import load_params
from tract_estimator.core.errors import ParameterError
from tract_estimator.core.loads import WHEEL_NAMES
from tract_estimator.core.model import VehicleModel
from tract_estimator.core.ranges import ROAD_RANGES
from tract_estimator.core.steady_state import SteadyStateLimits, steady_state_limits
from tract_estimator.core.units import STANDARD_GRAVITY_MPS2, n_to_lbf

if TYPE_CHECKING:
    from tract_estimator.core.params import TractionParams


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``limits`` subcommand."""
    parser = subparsers.add_parser(
        'limits', help='steady-state traction limits, loads and torque caps of a vehicle',
        description='Traction-limited drive force from standstill (Gillespie eqs 2-23 .. '
                    '2-26 and the extensions), the tire loads at that limit, the maximum '
                    'acceleration, and the engine torque cap in every forward gear.')
    parser.add_argument('--params', required=True, metavar='FILE',
                        help='ROS parameter file of the vehicle (e.g. config/gillespie_rwd.yaml)')
    parser.add_argument('--mu', type=float, metavar='X',
                        help='peak friction coefficient to use instead of the file\'s '
                             f"road.friction_coefficient, in "
                             f"{ROAD_RANGES['friction_coefficient'].interval}")
    parser.add_argument('--json', action='store_true',
                        help='print one JSON object instead of a table')
    parser.set_defaults(handler=run)


def limits_document(params: TractionParams, result: SteadyStateLimits) -> dict[str, object]:
    """The JSON object of ``tract limits --json`` (SI units, plus pound-force for the book)."""
    limit = result.limit
    return {
        'friction_coefficient': limit.friction_coefficient,
        'traction_limit_n': limit.force_n,
        'traction_limit_lbf': n_to_lbf(limit.force_n),
        'limited_by': limit.limited_by,
        'limit_reason': limit.reason.value,
        'max_accel_mps2': result.max_accel_mps2,
        'max_accel_g': result.max_accel_mps2 / STANDARD_GRAVITY_MPS2,
        'wheel_loads_n': result.loads_at_limit.as_dict(),
        'axle_loads_n': {'front': result.loads_at_limit.front_axle_n,
                         'rear': result.loads_at_limit.rear_axle_n},
        'torque_cap_nm': list(result.torque_caps_nm),
        'gear_ratios': list(params.drivetrain.gear_ratios),
    }


def limits_table(params: TractionParams, result: SteadyStateLimits) -> str:
    """The readable report of ``tract limits``."""
    limit, loads = result.limit, result.loads_at_limit
    drivetrain = params.drivetrain
    lines = [
        f'Vehicle: {drivetrain.layout.value.upper()}, front {drivetrain.front_axle.value} / '
        f'{drivetrain.front_differential.value}, rear {drivetrain.rear_axle.value} / '
        f'{drivetrain.rear_differential.value}, mass {params.vehicle.mass_kg:.1f} kg, '
        f'mu {limit.friction_coefficient:g}',
        '',
        f'Traction limit     {limit.force_n:10.1f} N   ({n_to_lbf(limit.force_n):.0f} lb)',
        f'Limited by         {limit.limited_by} ({limit.reason.value.replace("_", " ")})',
        f'Max acceleration   {result.max_accel_mps2:10.3f} m/s^2 '
        f'({result.max_accel_mps2 / STANDARD_GRAVITY_MPS2:.4f} g)',
        '',
        'Loads at the limit       N         lb',
        f'  front axle     {loads.front_axle_n:10.1f} {n_to_lbf(loads.front_axle_n):10.1f}',
        f'  rear axle      {loads.rear_axle_n:10.1f} {n_to_lbf(loads.rear_axle_n):10.1f}',
    ]
    for name, load in zip(WHEEL_NAMES, loads.as_tuple(), strict=True):
        marker = '  <- limiting' if name == limit.limited_by else ''
        lines.append(f'  {name:<13}{load:10.1f} {n_to_lbf(load):10.1f}{marker}')
    lines += ['', 'Torque cap per gear   ratio   cap [N m]']
    for index, (ratio, cap) in enumerate(
            zip(drivetrain.gear_ratios, result.torque_caps_nm, strict=True), start=1):
        lines.append(f'  gear {index:<14}{ratio:6.2f} {cap:11.1f}')
    return '\n'.join(lines)


def run(arguments: argparse.Namespace) -> int:
    """Print the limits; exit 2 with the problems listed when the parameters are invalid."""
    try:
        params = load_params(arguments.params)
        if arguments.mu is not None:
            params = params.with_friction(arguments.mu)
    except ParameterError as err:
        print(f'tract limits: {err}', file=sys.stderr)
        return exit_code(err)
    result = steady_state_limits(VehicleModel.from_params(params))
    if arguments.json:
        print(json.dumps(limits_document(params, result), indent=2))
    else:
        print(limits_table(params, result))
    return ExitCode.OK

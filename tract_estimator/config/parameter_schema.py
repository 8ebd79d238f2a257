"""Every vehicle, drivetrain and road parameter: name, ROS type, default and description.

One table serves the YAML loader (types, required keys) and the node (parameter declarations
with descriptors). Defaults are the example vehicle of ``docs/interfaces.md``. The ranges are those
of :mod:`tract_estimator.core.ranges`, which the core's dataclasses check too; the relations
between parameters (CG inside the wheelbase, ...) are checked by the dataclasses alone.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, replace
from enum import StrEnum

from tract_estimator.core.params import AxleType, Differential, Layout
from tract_estimator.core.ranges import DRIVETRAIN_RANGES, ROAD_RANGES, VEHICLE_RANGES, Range


class ParameterKind(StrEnum):
    """ROS parameter type of a parameter."""

    BOOL = 'bool'
    DOUBLE = 'double'
    DOUBLE_ARRAY = 'double_array'
    STRING = 'string'
    STRING_ARRAY = 'string_array'
    INTEGER_ARRAY = 'integer_array'


@dataclass(frozen=True, slots=True)
class ParameterSpec:
    """One parameter of the ROS parameter file.

    Attributes:
        name: Dotted name, e.g. ``vehicle.mass_kg``.
        kind: ROS type.
        default: Value the node starts with when no file sets it.
        description: What it is, with its unit.
        required: Whether a parameter file given to a CLI must set it.
        choices: Allowed strings of a STRING parameter.
        range: Closed range a DOUBLE (each entry of a DOUBLE_ARRAY) must lie in; rclpy
            enforces it for a DOUBLE through the descriptor.
        read_only: Whether the node refuses to change it after start-up.
    """

    name: str
    kind: ParameterKind
    default: bool | float | str | tuple[float, ...] | tuple[str, ...] | tuple[int, ...]
    description: str
    required: bool = True
    choices: tuple[str, ...] = ()
    range: Range | None = None
    read_only: bool = False


def _choices(enum_type: type[StrEnum]) -> tuple[str, ...]:
    return tuple(member.value for member in enum_type)


_D = ParameterKind.DOUBLE
_PHYSICS_WITHOUT_RANGES = (
    ParameterSpec('vehicle.mass_kg', _D, 1500.0, 'Vehicle mass M [kg]'),
    ParameterSpec('vehicle.wheelbase_m', _D, 2.7, 'Wheelbase L [m]'),
    ParameterSpec('vehicle.cg_to_front_axle_m', _D, 1.2,
                  "Front axle to CG, Gillespie's b [m]; static rear load is W b/L"),
    ParameterSpec('vehicle.cg_height_m', _D, 0.55, 'CG height h [m]'),
    ParameterSpec('vehicle.track_front_m', _D, 1.5, 'Front track [m]'),
    ParameterSpec('vehicle.track_rear_m', _D, 1.5, 'Rear track [m]'),
    ParameterSpec('vehicle.tire_radius_m', _D, 0.32, 'Tire rolling radius r [m]'),
    ParameterSpec('vehicle.roll_stiffness_front_nm_per_rad', _D, 60000.0,
                  'Front suspension roll stiffness K_phi_f [N m/rad]'),
    ParameterSpec('vehicle.roll_stiffness_rear_nm_per_rad', _D, 40000.0,
                  'Rear suspension roll stiffness K_phi_r [N m/rad]'),
    ParameterSpec('vehicle.wheel_inertia_kgm2', _D, 1.0,
                  'Inertia of one wheel with its axle shaft I_w [kg m^2]'),
    ParameterSpec('vehicle.drag_area_m2', _D, 0.0,
                  'Drag coefficient times frontal area C_D A [m^2]; 0 neglects drag',
                  required=False),
    ParameterSpec('vehicle.pitch_frequency_hz', _D, 0.0,
                  "Natural frequency of the body's pitch mode [Hz]: the load transfer follows "
                  'it; 0 takes the transfer as instantaneous', required=False),
    ParameterSpec('vehicle.pitch_damping_ratio', _D, 0.5, 'Damping ratio of the pitch mode',
                  required=False),
    ParameterSpec('drivetrain.layout', ParameterKind.STRING, 'rwd', 'Driven axles',
                  choices=_choices(Layout)),
    ParameterSpec('drivetrain.front_axle', ParameterKind.STRING, 'independent',
                  'Front axle: solid (live axle) or independent (chassis-mounted diff)',
                  choices=_choices(AxleType)),
    ParameterSpec('drivetrain.rear_axle', ParameterKind.STRING, 'solid',
                  'Rear axle: solid (live axle) or independent (chassis-mounted diff)',
                  choices=_choices(AxleType)),
    ParameterSpec('drivetrain.front_differential', ParameterKind.STRING, 'open',
                  'Front differential', choices=_choices(Differential)),
    ParameterSpec('drivetrain.rear_differential', ParameterKind.STRING, 'open',
                  'Rear differential', choices=_choices(Differential)),
    ParameterSpec('drivetrain.torque_bias_ratio', _D, 1.0,
                  'Torque bias ratio of a limited_slip differential'),
    ParameterSpec('drivetrain.front_torque_fraction', _D, 0.0,
                  'Share of the drive force on the front axle (awd only)'),
    ParameterSpec('drivetrain.gear_ratios', ParameterKind.DOUBLE_ARRAY,
                  (3.8, 2.2, 1.5, 1.0, 0.8), 'Transmission ratio N_t of each forward gear'),
    ParameterSpec('drivetrain.gear_efficiencies', ParameterKind.DOUBLE_ARRAY,
                  (0.95, 0.95, 0.96, 0.97, 0.96),
                  'Overall efficiency eta_tf of each forward gear'),
    ParameterSpec('drivetrain.reverse_ratio', _D, 3.5,
                  'Magnitude of the reverse transmission ratio'),
    ParameterSpec('drivetrain.reverse_efficiency', _D, 0.95,
                  'Overall efficiency eta_tf in reverse', required=False),
    ParameterSpec('drivetrain.final_drive_ratio', _D, 3.45, 'Final drive ratio N_f'),
    ParameterSpec('drivetrain.engine_inertia_kgm2', _D, 0.2,
                  'Engine plus transmission input side inertia I_e + I_t [kg m^2]'),
    ParameterSpec('drivetrain.driveshaft_inertia_kgm2', _D, 0.05,
                  'Driveshaft inertia I_d [kg m^2]'),
    ParameterSpec('road.friction_coefficient', _D, 0.8,
                  'Peak tire-road friction coefficient mu'),
    ParameterSpec('road.grade_percent', _D, 0.0, 'Road grade [%], positive uphill',
                  required=False),
    ParameterSpec('road.rolling_resistance_coefficient', _D, 0.0,
                  'Rolling resistance coefficient f_r; 0 neglects it', required=False),
    ParameterSpec('road.air_density_kgpm3', _D, 1.225, 'Air density for drag [kg/m^3]',
                  required=False),
)

_RANGES = {'vehicle': VEHICLE_RANGES, 'drivetrain': DRIVETRAIN_RANGES, 'road': ROAD_RANGES}


def _with_range(spec: ParameterSpec) -> ParameterSpec:
    if spec.kind not in (ParameterKind.DOUBLE, ParameterKind.DOUBLE_ARRAY):
        return spec
    group, name = spec.name.split('.', 1)
    return replace(spec, range=_RANGES[group][name])


PHYSICS_PARAMETERS: tuple[ParameterSpec, ...] = tuple(
    _with_range(spec) for spec in _PHYSICS_WITHOUT_RANGES)
"""The parameters of :class:`tract_estimator.core.params.TractionParams`, in file order; every
number has its range from :mod:`tract_estimator.core.ranges`."""

PHYSICS_GROUPS = ('vehicle', 'drivetrain', 'road')
"""Top-level groups whose every key must be one of :data:`PHYSICS_PARAMETERS`."""


def value_problem(spec: ParameterSpec, value: object) -> str | None:
    """A problem line if ``value`` does not have the spec's ROS type, or lies outside its range.

    The same words serve the ``tract`` commands' file reader and the node.
    """
    if spec.kind is ParameterKind.DOUBLE:
        if isinstance(value, float):
            return spec.range.problem(spec.name, value) if spec.range else None
        if isinstance(value, int) and not isinstance(value, bool):
            return (f'{spec.name} = {value!r}: must be a floating-point number '
                    f'(write {value}.0: ROS parameters are typed)')
        return f'{spec.name} = {value!r}: must be a floating-point number{_string_hint(value)}'
    if spec.kind is ParameterKind.DOUBLE_ARRAY:
        if isinstance(value, list | tuple) and value and all(
                isinstance(item, float) for item in value):
            return None
        return f'{spec.name} = {value!r}: must be a non-empty list of floating-point numbers'
    if spec.kind is ParameterKind.BOOL:
        return None if isinstance(value, bool) else (
            f'{spec.name} = {value!r}: must be true or false')
    if spec.kind is ParameterKind.STRING_ARRAY:
        if isinstance(value, list | tuple) and value and all(
                isinstance(item, str) for item in value):
            return None
        return (f'{spec.name} = {value!r}: must be a non-empty list of strings (quote each '
                "item, e.g. ['1:1', '78:0'])")
    if spec.kind is ParameterKind.INTEGER_ARRAY:
        if isinstance(value, list | tuple) and value and all(
                isinstance(item, int) and not isinstance(item, bool) for item in value):
            return None
        return (f'{spec.name} = {value!r}: must be a non-empty list of integers (no decimal '
                'point)')
    if not isinstance(value, str):
        return f'{spec.name} = {value!r}: must be a string, one of {" | ".join(spec.choices)}'
    if spec.choices and value not in spec.choices:
        return f'{spec.name} = {value!r}: must be one of {" | ".join(spec.choices)}'
    return None


def _string_hint(value: object) -> str:
    if not isinstance(value, str):
        return ''
    try:
        float(value)
    except ValueError:
        return ''
    return (' (rcl reads it as a string: a double must be a normal floating-point number, '
            'not beyond 1.8e308 nor below 2.2e-308 in magnitude)')


def unknown_problem(name: str, specs: Iterable[ParameterSpec]) -> str:
    """The problem line of a key in a group that names no parameter, listing the group's keys."""
    group = name.split('.', 1)[0]
    known = ', '.join(spec.name.split('.', 1)[1] for spec in specs
                      if spec.name.startswith(f'{group}.'))
    return f'{name}: unknown parameter; {group} has: {known}'


def missing_problems(given: Iterable[str], specs: Iterable[ParameterSpec]) -> list[str]:
    """One problem line per required parameter of ``specs`` not among the names ``given``."""
    present = set(given)
    return [f'{spec.name}: missing ({spec.description})' for spec in specs
            if spec.required and spec.name not in present]

"""Every vehicle, drivetrain and road parameter: name, ROS type, default and description.

One table serves the YAML loader (types, required keys) and the node (parameter declarations
with descriptors). Defaults are the example vehicle of ``docs/interfaces.md``. Physical validity
(positive mass, CG inside the wheelbase, ...) is checked by the core's dataclasses, which know
the relations between parameters.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from tract_estimator.core.params import AxleType, Differential, Layout


class ParameterKind(StrEnum):
    """ROS parameter type of a parameter."""

    DOUBLE = 'double'
    DOUBLE_ARRAY = 'double_array'
    STRING = 'string'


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
        range: Closed range ``(low, high)`` a DOUBLE must lie in, enforced by rclpy too.
    """

    name: str
    kind: ParameterKind
    default: float | str | tuple[float, ...]
    description: str
    required: bool = True
    choices: tuple[str, ...] = ()
    range: tuple[float, float] | None = None


def _choices(enum_type: type[StrEnum]) -> tuple[str, ...]:
    return tuple(member.value for member in enum_type)


_D = ParameterKind.DOUBLE
PHYSICS_PARAMETERS: tuple[ParameterSpec, ...] = (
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
                  'it; 0 takes the transfer as instantaneous', required=False, range=(0.0, 20.0)),
    ParameterSpec('vehicle.pitch_damping_ratio', _D, 0.5,
                  'Damping ratio of the pitch mode, (0, 1)', required=False,
                  range=(0.01, 0.99)),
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
                  'Torque bias ratio of a limited_slip differential, >= 1', range=(1.0, 100.0)),
    ParameterSpec('drivetrain.front_torque_fraction', _D, 0.0,
                  'Share of the drive force on the front axle (awd only), 0..1',
                  range=(0.0, 1.0)),
    ParameterSpec('drivetrain.gear_ratios', ParameterKind.DOUBLE_ARRAY,
                  (3.8, 2.2, 1.5, 1.0, 0.8), 'Transmission ratio N_t of each forward gear'),
    ParameterSpec('drivetrain.gear_efficiencies', ParameterKind.DOUBLE_ARRAY,
                  (0.95, 0.95, 0.96, 0.97, 0.96),
                  'Overall efficiency eta_tf of each forward gear, (0, 1]'),
    ParameterSpec('drivetrain.reverse_ratio', _D, 3.5,
                  'Magnitude of the reverse transmission ratio'),
    ParameterSpec('drivetrain.reverse_efficiency', _D, 0.95,
                  'Overall efficiency eta_tf in reverse, (0, 1]',
                  required=False, range=(0.0, 1.0)),
    ParameterSpec('drivetrain.final_drive_ratio', _D, 3.45, 'Final drive ratio N_f'),
    ParameterSpec('drivetrain.engine_inertia_kgm2', _D, 0.2,
                  'Engine plus transmission input side inertia I_e + I_t [kg m^2]'),
    ParameterSpec('drivetrain.driveshaft_inertia_kgm2', _D, 0.05,
                  'Driveshaft inertia I_d [kg m^2]'),
    ParameterSpec('road.friction_coefficient', _D, 0.8,
                  'Peak tire-road friction coefficient mu, (0, 2]', range=(0.0, 2.0)),
    ParameterSpec('road.grade_percent', _D, 0.0, 'Road grade [%], positive uphill',
                  required=False, range=(-50.0, 50.0)),
    ParameterSpec('road.rolling_resistance_coefficient', _D, 0.0,
                  'Rolling resistance coefficient f_r; 0 neglects it', required=False,
                  range=(0.0, 0.1)),
    ParameterSpec('road.air_density_kgpm3', _D, 1.225, 'Air density for drag [kg/m^3]',
                  required=False, range=(0.0, 2.0)),
)
"""The parameters of :class:`tract_estimator.core.params.TractionParams`, in file order."""

PHYSICS_GROUPS = ('vehicle', 'drivetrain', 'road')
"""Top-level groups whose every key must be one of :data:`PHYSICS_PARAMETERS`."""

"""Vehicle, drivetrain and road parameters, in SI units, validated once at construction.

The field names are those of the ROS parameter file in ``docs/interfaces.md`` (``vehicle.mass_kg``
and so on), so that a problem can be reported under the dotted name the user wrote.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import Final

from tract_estimator.core.errors import ParameterError
from tract_estimator.core.ranges import (
    DRIVETRAIN_RANGES,
    MAX_FORWARD_GEARS,
    ROAD_RANGES,
    VEHICLE_RANGES,
    check,
)
from tract_estimator.core.units import STANDARD_GRAVITY_MPS2

CG_SHARE_OF_WHEELBASE = (0.05, 0.95)
"""Where the CG may lie between the axles, as a share of the wheelbase from the front axle:
each axle carries at least 5 % of the weight at rest (a car 40-60 %, an unladen truck 30 % on
the rear)."""

MAX_FRICTION_COEFFICIENT: Final = ROAD_RANGES['friction_coefficient'].high
"""Upper bound accepted for a peak tire-road friction coefficient (racing slicks reach ~1.8)."""


class Layout(StrEnum):
    """Which axles the engine drives."""

    RWD = 'rwd'
    FWD = 'fwd'
    AWD = 'awd'


class AxleType(StrEnum):
    """How a drive axle carries its differential."""

    SOLID = 'solid'
    """Live axle: the differential sits in the axle, so drive torque rolls the chassis."""
    INDEPENDENT = 'independent'
    """Chassis-mounted differential: the torque reaction stays in the chassis."""


class Differential(StrEnum):
    """How a differential shares torque between the two wheels of an axle."""

    OPEN = 'open'
    LOCKED = 'locked'
    LIMITED_SLIP = 'limited_slip'


def check_non_negative(problems: list[str], name: str, value: float) -> None:
    """Append a problem line unless ``value`` is a finite number >= 0."""
    if not (math.isfinite(value) and value >= 0.0):
        problems.append(f'{name} = {value!r}: must be a finite number >= 0')


def check_range(problems: list[str], name: str, value: float, low: float, high: float,
                *, low_open: bool = False) -> None:
    """Append a problem line unless ``value`` lies in [low, high] ((low, high] if low_open)."""
    low_ok = value > low if low_open else value >= low
    if not (math.isfinite(value) and low_ok and value <= high):
        bracket = '(' if low_open else '['
        problems.append(f'{name} = {value!r}: must be in {bracket}{low:g}, {high:g}]')


@dataclass(frozen=True, slots=True)
class VehicleParams:
    """Mass, geometry, suspension and wheel properties of the vehicle.

    Attributes:
        mass_kg: Vehicle mass M [kg], W = M g.
        wheelbase_m: Wheelbase L [m].
        cg_to_front_axle_m: Distance b from the front axle back to the CG [m]; static rear
            load is W b / L.
        cg_height_m: CG height h above the ground [m].
        track_front_m: Front track (tread) [m].
        track_rear_m: Rear track (tread) [m].
        tire_radius_m: Tire rolling radius r [m].
        roll_stiffness_front_nm_per_rad: Front suspension roll stiffness K_phi_f [N m/rad].
        roll_stiffness_rear_nm_per_rad: Rear suspension roll stiffness K_phi_r [N m/rad].
        wheel_inertia_kgm2: Inertia of one wheel with its axle shaft I_w [kg m^2].
        drag_area_m2: Aerodynamic drag coefficient times frontal area, C_D A [m^2].
        pitch_frequency_hz: Natural frequency of the body's pitch on its suspension [Hz]; the
            longitudinal load transfer follows the quasi-static one through this mode. 0
            (the default) takes the transfer as instantaneous, as the book does.
        pitch_damping_ratio: Damping ratio of that mode, in (0, 1).
    """

    mass_kg: float
    wheelbase_m: float
    cg_to_front_axle_m: float
    cg_height_m: float
    track_front_m: float
    track_rear_m: float
    tire_radius_m: float
    roll_stiffness_front_nm_per_rad: float
    roll_stiffness_rear_nm_per_rad: float
    wheel_inertia_kgm2: float
    drag_area_m2: float = 0.0
    pitch_frequency_hz: float = 0.0
    pitch_damping_ratio: float = 0.5

    def problems(self, prefix: str = 'vehicle') -> list[str]:
        """Every non-physical value, one line each with its dotted name and allowed range.

        Each field must lie in its range of :data:`~tract_estimator.core.ranges.VEHICLE_RANGES`;
        the CG must lie strictly inside the wheelbase and the two roll stiffnesses must not
        both be zero.
        """
        found: list[str] = []
        for name in VEHICLE_RANGES:
            check(found, VEHICLE_RANGES, prefix, name, getattr(self, name))
        wheelbase = self.wheelbase_m
        if VEHICLE_RANGES['wheelbase_m'].contains(wheelbase):
            # Each axle carries at least 5 % of the weight at rest: with none on the driven
            # axle there is no traction to estimate (the limit is 0 and the margin -inf).
            low, high = CG_SHARE_OF_WHEELBASE
            if not low * wheelbase <= self.cg_to_front_axle_m <= high * wheelbase:
                found.append(f'{prefix}.cg_to_front_axle_m = {self.cg_to_front_axle_m!r}: must '
                             f'be inside the wheelbase, in [{low * wheelbase:g}, '
                             f'{high * wheelbase:g}] ({low:g} to {high:g} of '
                             f'{prefix}.wheelbase_m)')
        total_roll = self.roll_stiffness_front_nm_per_rad + self.roll_stiffness_rear_nm_per_rad
        if math.isfinite(total_roll) and total_roll <= 0.0:
            found.append(f'{prefix}.roll_stiffness_front_nm_per_rad + '
                         f'{prefix}.roll_stiffness_rear_nm_per_rad = {total_roll!r}: '
                         'must be > 0')
        return found

    @property
    def cg_to_rear_axle_m(self) -> float:
        """Gillespie's c = L - b [m]; static front load is W c / L."""
        return self.wheelbase_m - self.cg_to_front_axle_m

    @property
    def weight_n(self) -> float:
        """Vehicle weight W = M g [N]."""
        return self.mass_kg * STANDARD_GRAVITY_MPS2


@dataclass(frozen=True, slots=True)
class DrivetrainParams:
    """Layout, axles, differentials, gearbox and rotating inertias.

    Attributes:
        layout: Driven axles.
        front_axle: Front axle construction (matters when the front axle is driven or when
            the other axle's drive torque rolls the chassis).
        rear_axle: Rear axle construction.
        front_differential: Front differential type.
        rear_differential: Rear differential type.
        torque_bias_ratio: Torque bias ratio TBR >= 1 of a ``limited_slip`` differential.
        front_torque_fraction: Share phi of the drive force sent to the front axle (AWD only).
        gear_ratios: Transmission ratio N_t of each forward gear, first gear first.
        gear_efficiencies: Combined transmission and final-drive efficiency eta_tf per gear.
        reverse_ratio: Magnitude of the reverse transmission ratio.
        reverse_efficiency: eta_tf in reverse.
        final_drive_ratio: Final drive ratio N_f (both axles of an AWD car).
        engine_inertia_kgm2: Engine plus transmission input side, I_e + I_t [kg m^2].
        driveshaft_inertia_kgm2: Driveshaft I_d [kg m^2].
    """

    layout: Layout
    front_axle: AxleType
    rear_axle: AxleType
    front_differential: Differential
    rear_differential: Differential
    torque_bias_ratio: float
    front_torque_fraction: float
    gear_ratios: tuple[float, ...]
    gear_efficiencies: tuple[float, ...]
    reverse_ratio: float
    reverse_efficiency: float
    final_drive_ratio: float
    engine_inertia_kgm2: float
    driveshaft_inertia_kgm2: float

    def problems(self, prefix: str = 'drivetrain') -> list[str]:
        """Every non-physical value, one line each with its dotted name and allowed range.

        Each number (each entry of the gear lists) must lie in its range of
        :data:`~tract_estimator.core.ranges.DRIVETRAIN_RANGES`; there must be 1 to
        :data:`~tract_estimator.core.ranges.MAX_FORWARD_GEARS` forward gears, with one
        efficiency each.
        """
        found: list[str] = []
        for name, enum_type in (('layout', Layout), ('front_axle', AxleType),
                                ('rear_axle', AxleType), ('front_differential', Differential),
                                ('rear_differential', Differential)):
            value = getattr(self, name)
            if not isinstance(value, enum_type):
                allowed = ' | '.join(member.value for member in enum_type)
                found.append(f'{prefix}.{name} = {value!r}: must be one of {allowed}')
        if not self.gear_ratios:
            found.append(f'{prefix}.gear_ratios = []: must list at least one forward gear')
        elif len(self.gear_ratios) > MAX_FORWARD_GEARS:
            found.append(f'{prefix}.gear_ratios has {len(self.gear_ratios)} entries: must list '
                         f'at most {MAX_FORWARD_GEARS} forward gears')
        if len(self.gear_ratios) != len(self.gear_efficiencies):
            found.append(f'{prefix}.gear_efficiencies has {len(self.gear_efficiencies)} '
                         f'entries: must have one per gear, as {prefix}.gear_ratios has '
                         f'({len(self.gear_ratios)})')
        for list_name in ('gear_ratios', 'gear_efficiencies'):
            entry_range = DRIVETRAIN_RANGES[list_name]
            for index, value in enumerate(getattr(self, list_name)):
                problem = entry_range.problem(f'{prefix}.{list_name}[{index}]', value)
                if problem:
                    found.append(problem)
        for name in DRIVETRAIN_RANGES:
            if name not in ('gear_ratios', 'gear_efficiencies'):
                check(found, DRIVETRAIN_RANGES, prefix, name, getattr(self, name))
        return found

    @property
    def gear_count(self) -> int:
        """Number of forward gears."""
        return len(self.gear_ratios)

    @property
    def effective_front_torque_fraction(self) -> float:
        """Share of the drive force on the front axle: 0 for RWD, 1 for FWD, phi for AWD."""
        if self.layout is Layout.RWD:
            return 0.0
        if self.layout is Layout.FWD:
            return 1.0
        return self.front_torque_fraction


@dataclass(frozen=True, slots=True)
class RoadParams:
    """The road under the tires.

    Attributes:
        friction_coefficient: Peak tire-road friction coefficient mu.
        grade_percent: Road grade, rise over run in percent, positive uphill.
        rolling_resistance_coefficient: Rolling resistance coefficient f_r.
        air_density_kgpm3: Air density for aerodynamic drag [kg/m^3].
    """

    friction_coefficient: float
    grade_percent: float = 0.0
    rolling_resistance_coefficient: float = 0.0
    air_density_kgpm3: float = 1.225

    def problems(self, prefix: str = 'road') -> list[str]:
        """Every value outside its range of :data:`~tract_estimator.core.ranges.ROAD_RANGES`."""
        found: list[str] = []
        for name in ROAD_RANGES:
            check(found, ROAD_RANGES, prefix, name, getattr(self, name))
        return found

    @property
    def grade_rad(self) -> float:
        """Road grade angle theta [rad]."""
        return math.atan(self.grade_percent / 100.0)


@dataclass(frozen=True, slots=True)
class TractionParams:
    """Everything the physics needs: vehicle, drivetrain and road, validated together.

    Construction raises :class:`ParameterError` listing every problem at once.
    """

    vehicle: VehicleParams
    drivetrain: DrivetrainParams
    road: RoadParams = field(default_factory=lambda: RoadParams(friction_coefficient=0.8))

    def __post_init__(self) -> None:
        """Validate all three groups together, so one error lists every problem."""
        problems = [*self.vehicle.problems(), *self.drivetrain.problems(),
                    *self.road.problems()]
        if problems:
            raise ParameterError(problems)

    def with_friction(self, friction_coefficient: float) -> TractionParams:
        """A copy with another peak friction coefficient (validated like any other)."""
        return replace(self, road=replace(self.road, friction_coefficient=friction_coefficient))

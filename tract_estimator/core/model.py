"""The vehicle reduced to the constants the load and limit equations need.

:class:`VehicleModel` is built once from validated :class:`TractionParams`; every per-message
computation then works on plain floats. Conventions used throughout the core:

* drive forces are signed, positive forward; ``direction`` is +1 forward, -1 in reverse;
* the lateral shift ``delta`` of an axle is positive when it loads the *left* wheel, which then
  carries ``W_axle / 2 + delta`` and the right wheel ``W_axle / 2 - delta``. With the book's
  sense of engine rotation, drive torque on a solid rear axle unloads the right rear wheel
  (Gillespie: ``W_rr = W_r / 2 - W_y``) and, through the chassis, the left front wheel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from tract_estimator.compiled import register_pickling
from tract_estimator.core.driveline import (
    NEUTRAL,
    REVERSE,
    GearModel,
    driven_wheel_count,
    gear_model,
    unknown_gear_message,
)
from tract_estimator.core.errors import OperatingPointError
from tract_estimator.core.params import AxleType, Differential, Layout, TractionParams


@dataclass(frozen=True, slots=True)
class AxleModel:
    """One axle's share of the drive and how its wheels share load and torque.

    Attributes:
        name: ``front`` or ``rear``.
        drive_share: Fraction of the total drive force this axle carries (0 when undriven).
        bias_ratio: Largest ratio of heavy-wheel to light-wheel force the differential allows:
            1 for open, TBR for limited slip, ``inf`` for locked.
        lateral_shift_per_n: d(delta)/dF [N per N of total drive force]: the load the drive
            torque moves from the right to the left wheel of this axle (eqs 2-14 .. 2-18b).
    """

    name: str
    drive_share: float
    bias_ratio: float
    lateral_shift_per_n: float


def _bias_ratio(differential: Differential, torque_bias_ratio: float) -> float:
    if differential is Differential.OPEN:
        return 1.0
    if differential is Differential.LIMITED_SLIP:
        return torque_bias_ratio
    return math.inf


@dataclass(frozen=True, slots=True)
class VehicleModel:
    """Constants of one vehicle on one road, derived from :class:`TractionParams`.

    Attributes:
        params: The parameters it was built from.
        mass_kg: Vehicle mass M [kg].
        weight_normal_n: Weight component normal to the road, W cos(theta) [N].
        weight_grade_n: Weight component down the slope, W sin(theta) [N] (positive uphill).
        wheelbase_m: L [m].
        cg_to_front_axle_m: b [m].
        cg_to_rear_axle_m: c = L - b [m].
        cg_height_m: h [m].
        tire_radius_m: r [m].
        translating_mass_kg: M plus the non-driven wheels' inertia reflected to the ground
            (n I_w / r^2), the mass the net ground force accelerates [kg].
        rolling_resistance_n: f_r W cos(theta) [N].
        drag_n_per_mps2: 1/2 rho C_D A [N s^2/m^2]; drag is assumed to act at CG height.
        front: Front axle.
        rear: Rear axle.
        gears: :class:`GearModel` per gear index, reverse and neutral included.
        drive_weights: Each wheel's share of the drive, front_left .. rear_right: half its
            axle's share (0 for an undriven wheel); they sum to 1.
        driven_wheels: Which wheels the engine drives, front_left .. rear_right (those with
            a drive weight).
        layout: The drivetrain layout (``drivetrain.layout``).
        friction_coefficient: Peak friction coefficient of the road the model was built for
            (``road.friction_coefficient``).
        wheel_inertia_kgm2: I_w of one wheel [kg m^2] (``vehicle.wheel_inertia_kgm2``).
        pitch_frequency_hz: The body's pitch mode [Hz], 0 for none
            (``vehicle.pitch_frequency_hz``).
        pitch_damping_ratio: Its damping ratio (``vehicle.pitch_damping_ratio``).

    The last five are copies of parameters that the per-sample code reads: from here they are
    native fields of the compiled model rather than attributes of the parameter objects.
    """

    params: TractionParams
    mass_kg: float
    weight_normal_n: float
    weight_grade_n: float
    wheelbase_m: float
    cg_to_front_axle_m: float
    cg_to_rear_axle_m: float
    cg_height_m: float
    tire_radius_m: float
    translating_mass_kg: float
    rolling_resistance_n: float
    drag_n_per_mps2: float
    front: AxleModel
    rear: AxleModel
    gears: dict[int, GearModel]
    drive_weights: tuple[float, float, float, float]
    driven_wheels: tuple[bool, bool, bool, bool]
    layout: Layout
    friction_coefficient: float
    wheel_inertia_kgm2: float
    pitch_frequency_hz: float
    pitch_damping_ratio: float

    @classmethod
    def from_params(cls, params: TractionParams) -> VehicleModel:
        """Derive the model constants from validated parameters."""
        vehicle, drivetrain, road = params.vehicle, params.drivetrain, params.road
        front_share = drivetrain.effective_front_torque_fraction
        rear_share = 1.0 - front_share
        radius = vehicle.tire_radius_m
        # Driveshaft torque into an axle's differential per newton at the ground: T_d = F r/N_f
        # (Gillespie eq 2-15). Only solid axles pass it to the chassis as a roll torque.
        pinion_per_n = radius / drivetrain.final_drive_ratio
        front_pinion = pinion_per_n * front_share * (drivetrain.front_axle is AxleType.SOLID)
        rear_pinion = pinion_per_n * rear_share * (drivetrain.rear_axle is AxleType.SOLID)
        roll_front = vehicle.roll_stiffness_front_nm_per_rad
        roll_total = roll_front + vehicle.roll_stiffness_rear_nm_per_rad
        # The chassis rolls until the suspensions hold the summed torque reaction,
        # K_phi phi = sum T_d; each suspension takes its share K_phi_i phi (eq 2-16, 2-17).
        front_suspension = roll_front / roll_total * (front_pinion + rear_pinion)
        rear_suspension = (front_pinion + rear_pinion) - front_suspension
        # Axle equilibrium: what the suspension does not take goes into the wheel loads,
        # W_y t = T_d - T_s (eq 2-14); an axle without pinion torque sees -T_s only.
        front = AxleModel(
            name='front', drive_share=front_share,
            bias_ratio=_bias_ratio(drivetrain.front_differential, drivetrain.torque_bias_ratio),
            lateral_shift_per_n=(front_pinion - front_suspension) / vehicle.track_front_m)
        rear = AxleModel(
            name='rear', drive_share=rear_share,
            bias_ratio=_bias_ratio(drivetrain.rear_differential, drivetrain.torque_bias_ratio),
            lateral_shift_per_n=(rear_pinion - rear_suspension) / vehicle.track_rear_m)
        undriven = 4 - driven_wheel_count(drivetrain)
        grade = road.grade_rad
        gears = {gear: gear_model(vehicle, drivetrain, gear)
                 for gear in (REVERSE, NEUTRAL, *range(1, drivetrain.gear_count + 1))}
        weights = (0.5 * front_share, 0.5 * front_share, 0.5 * rear_share, 0.5 * rear_share)
        return cls(
            params=params,
            mass_kg=vehicle.mass_kg,
            weight_normal_n=vehicle.weight_n * math.cos(grade),
            weight_grade_n=vehicle.weight_n * math.sin(grade),
            wheelbase_m=vehicle.wheelbase_m,
            cg_to_front_axle_m=vehicle.cg_to_front_axle_m,
            cg_to_rear_axle_m=vehicle.cg_to_rear_axle_m,
            cg_height_m=vehicle.cg_height_m,
            tire_radius_m=radius,
            translating_mass_kg=vehicle.mass_kg + undriven * vehicle.wheel_inertia_kgm2
            / radius**2,
            rolling_resistance_n=road.rolling_resistance_coefficient * vehicle.weight_n
            * math.cos(grade),
            drag_n_per_mps2=0.5 * road.air_density_kgpm3 * vehicle.drag_area_m2,
            front=front,
            rear=rear,
            gears=gears,
            drive_weights=weights,
            driven_wheels=(weights[0] > 0.0, weights[1] > 0.0, weights[2] > 0.0,
                           weights[3] > 0.0),
            layout=drivetrain.layout,
            friction_coefficient=road.friction_coefficient,
            wheel_inertia_kgm2=vehicle.wheel_inertia_kgm2,
            pitch_frequency_hz=vehicle.pitch_frequency_hz,
            pitch_damping_ratio=vehicle.pitch_damping_ratio,
        )

    @property
    def pitch_slope(self) -> float:
        """d(pitch force)/dF: the share of a drive-force change that accelerates the body."""
        return self.mass_kg / self.translating_mass_kg

    def gear(self, gear: int) -> GearModel:
        """The :class:`GearModel` of a gear index; raises OperatingPointError if unknown."""
        try:
            return self.gears[gear]
        except KeyError:
            raise OperatingPointError(
                unknown_gear_message(gear, self.params.drivetrain.gear_count)) from None

    def road_load_n(self, direction: int, speed_mps: float) -> float:
        """Resistance to motion in ``direction`` at ``speed_mps`` [N], positive rearward.

        Rolling resistance and drag oppose the direction of travel; grade always pulls back
        down the slope.
        """
        resistive = self.rolling_resistance_n + self.drag_n_per_mps2 * speed_mps * speed_mps
        return direction * resistive + self.weight_grade_n

    def pitch_offset_n(self, direction: int, speed_mps: float) -> float:
        """The pitch force at zero drive force [N].

        See :func:`~tract_estimator.core.loads.front_axle_load_n`, which adds the share of the
        drive force (:attr:`pitch_slope`) to it.
        """
        drag = direction * self.drag_n_per_mps2 * speed_mps * speed_mps
        return (-self.pitch_slope * self.road_load_n(direction, speed_mps)
                + self.weight_grade_n + drag)


register_pickling(globals())

"""The book's example vehicles and hypothesis strategies for random valid ones."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

from hypothesis import strategies as st

from tract_estimator.config.params_file import load_params
from tract_estimator.core.params import (
    AxleType,
    Differential,
    DrivetrainParams,
    Layout,
    RoadParams,
    TractionParams,
    VehicleParams,
)

CONFIG_DIR = Path(__file__).resolve().parents[2] / 'config'


def gillespie_rwd(**drivetrain: Any) -> TractionParams:
    """The book's rear-drive car, with drivetrain fields replaced as given."""
    params = load_params(CONFIG_DIR / 'gillespie_rwd.yaml')
    return replace(params, drivetrain=replace(params.drivetrain, **drivetrain))


def gillespie_fwd(**drivetrain: Any) -> TractionParams:
    """The book's front-drive car, with drivetrain fields replaced as given."""
    params = load_params(CONFIG_DIR / 'gillespie_fwd.yaml')
    return replace(params, drivetrain=replace(params.drivetrain, **drivetrain))


@st.composite
def vehicles(draw: st.DrawFn) -> VehicleParams:
    """A random but physical passenger car or light truck."""
    wheelbase = draw(st.floats(2.0, 4.0))
    return VehicleParams(
        mass_kg=draw(st.floats(600.0, 4000.0)),
        wheelbase_m=wheelbase,
        cg_to_front_axle_m=wheelbase * draw(st.floats(0.3, 0.7)),
        cg_height_m=draw(st.floats(0.3, 0.9)),
        track_front_m=draw(st.floats(1.2, 1.9)),
        track_rear_m=draw(st.floats(1.2, 1.9)),
        tire_radius_m=draw(st.floats(0.25, 0.45)),
        roll_stiffness_front_nm_per_rad=draw(st.floats(5_000.0, 200_000.0)),
        roll_stiffness_rear_nm_per_rad=draw(st.floats(5_000.0, 200_000.0)),
        wheel_inertia_kgm2=draw(st.floats(0.0, 3.0)),
        drag_area_m2=draw(st.sampled_from([0.0, 0.7])),
    )


@st.composite
def drivetrains(draw: st.DrawFn, *, layout: Layout | None = None) -> DrivetrainParams:
    """A random drivetrain; ``layout`` fixes the driven axles."""
    count = draw(st.integers(1, 8))
    ratios = sorted(draw(st.lists(st.floats(0.6, 5.0), min_size=count, max_size=count)),
                    reverse=True)
    return DrivetrainParams(
        layout=layout or draw(st.sampled_from(list(Layout))),
        front_axle=draw(st.sampled_from(list(AxleType))),
        rear_axle=draw(st.sampled_from(list(AxleType))),
        front_differential=draw(st.sampled_from(list(Differential))),
        rear_differential=draw(st.sampled_from(list(Differential))),
        torque_bias_ratio=draw(st.floats(1.0, 6.0)),
        front_torque_fraction=draw(st.floats(0.0, 1.0)),
        gear_ratios=tuple(ratios),
        gear_efficiencies=tuple(draw(st.lists(st.floats(0.8, 1.0), min_size=count,
                                              max_size=count))),
        reverse_ratio=draw(st.floats(2.0, 5.0)),
        reverse_efficiency=draw(st.floats(0.8, 1.0)),
        final_drive_ratio=draw(st.floats(2.0, 5.5)),
        engine_inertia_kgm2=draw(st.floats(0.0, 0.5)),
        driveshaft_inertia_kgm2=draw(st.floats(0.0, 0.2)),
    )


@st.composite
def roads(draw: st.DrawFn) -> RoadParams:
    """A random road: dry to ice, level or graded, with or without rolling resistance."""
    return RoadParams(
        friction_coefficient=draw(st.floats(0.05, 1.6)),
        grade_percent=draw(st.sampled_from([0.0, -8.0, 12.0])),
        rolling_resistance_coefficient=draw(st.sampled_from([0.0, 0.015])),
    )


@st.composite
def traction_params(draw: st.DrawFn, *, layout: Layout | None = None) -> TractionParams:
    """Random valid TractionParams."""
    return TractionParams(vehicle=draw(vehicles()), drivetrain=draw(drivetrains(layout=layout)),
                          road=draw(roads()))

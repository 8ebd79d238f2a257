"""The controller interface, the built-in controllers, their settings and loading by name."""

from __future__ import annotations

import math
import sys

import pytest

from tract_estimator.core.friction import FrictionSource
from tract_estimator.prototype import (
    BUILTIN_CONTROLLERS,
    CapLimiter,
    CapSlipController,
    ControlInput,
    ControllerLoadError,
    ControllerSettings,
    ControllerSettingsError,
    EstimatorState,
    PassThrough,
    TorqueController,
    load_controller,
)
from tract_estimator.runtime import Status

from .runs import REPO_ROOT

RWD = (False, False, True, True)


def _inputs(*, driver_nm: float = 200.0, cap_nm: float = 100.0, slip: float = 0.0,
            status: Status = Status.OK, period_s: float = 0.01) -> ControlInput:
    state = EstimatorState(
        stamp_ns=1_000_000_000, engine_torque_nm=driver_nm, gear=1, status=status,
        torque_cap_nm=cap_nm, cap_active=driver_nm > cap_nm, drive_force_n=0.0,
        traction_limit_n=4000.0, margin=0.0, speed_mps=5.0, accel_mps2=0.0,
        friction_coefficient=0.5, slip_ratio=(0.0, 0.0, slip, 0.5 * slip),
        wheel_loads_n=(4000.0, 4000.0, 4000.0, 4000.0), friction_std=0.05,
        friction_lower_bound=0.3, friction_utilization=0.5,
        friction_source=FrictionSource.PRIOR)
    return ControlInput(time_s=1.0, period_s=period_s, driver_torque_nm=driver_nm, gear=1,
                        wheel_speeds_radps=(15.0, 15.0, 16.0, 15.5), driven_wheels=RWD,
                        state=state)


@pytest.mark.parametrize('name', [*BUILTIN_CONTROLLERS])
def test_builtins_satisfy_the_protocol(name: str) -> None:
    """Every built-in controller is built from settings and is a TorqueController."""
    controller = load_controller(name)(ControllerSettings())
    assert isinstance(controller, TorqueController)
    assert math.isfinite(controller.torque_command_nm(_inputs()))


def test_driven_slip_is_the_largest_of_the_driven_wheels() -> None:
    """driven_slip_ratio ignores undriven wheels and takes the largest driven one."""
    inputs = _inputs(slip=0.3)
    assert inputs.driven_slip_ratio == 0.3
    front = ControlInput(**{**{field: getattr(inputs, field) for field in (
        'time_s', 'period_s', 'driver_torque_nm', 'gear', 'wheel_speeds_radps', 'state')},
        'driven_wheels': (True, True, False, False)})
    assert front.driven_slip_ratio == 0.0


def test_pass_through_ignores_the_estimator() -> None:
    """The none controller returns the driver's torque whatever the cap and slip."""
    assert PassThrough().torque_command_nm(_inputs(driver_nm=260.0, slip=5.0)) == 260.0


@pytest.mark.parametrize(('driver_nm', 'cap_nm', 'status', 'expected'), [
    (200.0, 100.0, Status.OK, 100.0),
    (80.0, 100.0, Status.OK, 80.0),
    (200.0, 0.0, Status.STALE, 0.0),  # the fallback cap is obeyed while STALE
    (200.0, 150.0, Status.INVALID, 150.0),
    (200.0, math.inf, Status.OK, 200.0),  # neutral: no cap
])
def test_cap_limiter_obeys_the_published_cap(driver_nm: float, cap_nm: float, status: Status,
                                             expected: float) -> None:
    """The cap controller commands min(driver, published cap) in every status."""
    inputs = _inputs(driver_nm=driver_nm, cap_nm=cap_nm, status=status)
    assert CapLimiter().torque_command_nm(inputs) == expected


def test_cap_slip_trims_only_when_slip_exceeds_the_target() -> None:
    """Below the target slip cap+slip is the cap; above it the command falls, never below 0."""
    controller = CapSlipController(ControllerSettings(target_slip=0.1, kp_nm=100.0,
                                                      ki_nm_per_s=500.0))
    assert controller.torque_command_nm(_inputs(slip=0.05)) == 100.0
    assert controller.integral_nm == 0.0
    trimmed = controller.torque_command_nm(_inputs(slip=0.3))
    assert trimmed == pytest.approx(100.0 - 100.0 * 0.2 - 500.0 * 0.2 * 0.01)
    for _ in range(1000):
        assert 0.0 <= controller.torque_command_nm(_inputs(slip=2.0)) <= 100.0


def test_cap_slip_integrator_is_clamped_against_windup() -> None:
    """A long spin winds the integrator only up to the capped torque; grip restores it fast."""
    controller = CapSlipController(ControllerSettings(target_slip=0.1, kp_nm=0.0,
                                                      ki_nm_per_s=1000.0))
    for _ in range(10_000):  # 100 s spinning at zero command
        controller.torque_command_nm(_inputs(slip=5.0))
    assert controller.integral_nm == 100.0
    # Unclamped it would hold ~490 000 N m of trim and take hours to drain; clamped, at slip 0 it
    # falls by ki * 0.1 * dt = 1 N m per call: back to the full cap after 100 calls (1 s).
    commands = [controller.torque_command_nm(_inputs(slip=0.0)) for _ in range(100)]
    assert commands[-1] == 100.0
    assert controller.integral_nm == 0.0


def test_cap_slip_resets_without_drive_torque() -> None:
    """When the driver lifts, the trim is dropped: the next launch starts from the cap."""
    controller = CapSlipController(ControllerSettings())
    controller.torque_command_nm(_inputs(slip=1.0))
    assert controller.integral_nm > 0.0
    assert controller.torque_command_nm(_inputs(driver_nm=0.0, slip=1.0)) == 0.0
    assert controller.integral_nm == 0.0


def test_settings_from_flat_reads_the_controller_group() -> None:
    """controller.* keys set the gains; unknown keys go to options; other groups are ignored."""
    settings = ControllerSettings.from_flat({
        'controller.target_slip': 0.08, 'controller.kp_nm': 10.0,
        'controller.ki_nm_per_s': 20.0, 'controller.my_gain': 3.0, 'road.mass': 1.0})
    assert (settings.target_slip, settings.kp_nm, settings.ki_nm_per_s) == (0.08, 10.0, 20.0)
    assert settings.options == {'my_gain': 3.0}
    assert ControllerSettings.from_flat({}) == ControllerSettings()


@pytest.mark.parametrize(('key', 'value', 'message'), [
    ('target_slip', 0.0, 'controller.target_slip = 0.0: must lie in (0, 1]'),
    ('target_slip', 1, 'write 1.0'),
    ('kp_nm', -1.0, 'controller.kp_nm = -1.0: must be a finite number >= 0'),
    ('ki_nm_per_s', 'fast', 'must be a floating-point number'),
])
def test_settings_reject_bad_values(key: str, value: object, message: str) -> None:
    """A bad controller parameter is named with its value and the allowed range."""
    with pytest.raises(ControllerSettingsError, match='invalid controller parameter') as caught:
        ControllerSettings.from_flat({f'controller.{key}': value}, source='car.yaml')
    assert message in str(caught.value)
    assert 'car.yaml' in str(caught.value)


def test_user_controller_loads_by_dotted_path() -> None:
    """examples.slip_limiter:SlipLimiter loads from the repository root and limits by slip."""
    factory = load_controller('examples.slip_limiter:SlipLimiter', search_path=REPO_ROOT)
    controller = factory(ControllerSettings(options={'reduce_rate_nm_per_s': 1000.0}))
    assert isinstance(controller, TorqueController)
    assert controller.torque_command_nm(_inputs(slip=0.0)) == 100.0
    assert controller.torque_command_nm(_inputs(slip=0.5)) == pytest.approx(90.0)
    assert str(REPO_ROOT) in sys.path


@pytest.mark.parametrize(('spec', 'message'), [
    ('pid', "unknown controller 'pid': use none, cap, cap+slip, or module.path:ClassName"),
    ('examples.no_such_module:Controller', "cannot import 'examples.no_such_module'"),
    ('examples.slip_limiter:NoSuchClass', "has no 'NoSuchClass' (it has: "),
    ('examples.slip_limiter:DEFAULT_REDUCE_RATE_NM_PER_S', 'is not a class or function'),
    ('examples.slip_limiter:', 'unknown controller'),
])
def test_bad_controller_specs_are_explained(spec: str, message: str) -> None:
    """A bad --controller value raises ControllerLoadError saying what is wrong."""
    with pytest.raises(ControllerLoadError) as caught:
        load_controller(spec, search_path=REPO_ROOT)
    assert message in str(caught.value)


def test_factory_without_a_controller_method_is_rejected() -> None:
    """A class without torque_command_nm fails when built, naming the missing method."""
    factory = load_controller('tract_estimator.prototype.errors:PrototypeError',
                              search_path=None)
    with pytest.raises(ControllerLoadError, match='torque_command_nm'):
        factory(ControllerSettings())

"""Input adapters: standard message types into the estimator's samples, read by field name."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from tests.core.vehicles import gillespie_rwd
from tract_estimator.core.units import LINEAR_SPEED_UNITS, SpeedUnit, TorqueUnit
from tract_estimator.runtime import (
    Estimator,
    GearSample,
    InputName,
    InputRejection,
    Status,
    TorqueSample,
    WheelSpeedSample,
)
from tract_estimator.runtime.adapters import (
    INPUT_TYPES,
    GearAdapter,
    InputAdapters,
    InputType,
    TorqueAdapter,
    WheelSpeedAdapter,
)

RECEIPT_NS = 7_000_000_123
JOINTS = ('fl_joint', 'fr_joint', 'rl_joint', 'rr_joint')


def _header(stamp_ns: int) -> SimpleNamespace:
    return SimpleNamespace(stamp=SimpleNamespace(sec=stamp_ns // 1_000_000_000,
                                                 nanosec=stamp_ns % 1_000_000_000),
                           frame_id='base_link')


def _joint_state(names: tuple[str, ...], velocity: tuple[float, ...],
                 stamp_ns: int = 5_000_000_000) -> SimpleNamespace:
    return SimpleNamespace(header=_header(stamp_ns), name=list(names), position=[],
                           velocity=list(velocity), effort=[])


def test_every_input_accepts_its_own_type_first() -> None:
    """Each input's first type is its own; the others are standard; every type is used once."""
    for name, types in INPUT_TYPES.items():
        assert types[0].native and types[0].stamped, name
        assert not any(type_.native for type_ in types[1:]), name
    assert sorted(type_ for types in INPUT_TYPES.values() for type_ in types) == sorted(InputType)


def test_native_messages_keep_their_header_stamp_or_take_the_receipt() -> None:
    """The estimator's own types: fields as they are, a zero stamp replaced by the receipt."""
    adapters = InputAdapters()
    torque = SimpleNamespace(header=_header(3), torque_nm=12.5)
    gear = SimpleNamespace(header=_header(0), gear=-1)
    speeds = SimpleNamespace(header=_header(9), front_left=1.0, front_right=2.0,
                             rear_left=3.0, rear_right=4.0)
    assert adapters.adapt(InputName.ENGINE_TORQUE, torque, RECEIPT_NS) == TorqueSample(3, 12.5)
    assert adapters.adapt(InputName.GEAR, gear, RECEIPT_NS) == GearSample(RECEIPT_NS, -1)
    assert adapters.adapt(InputName.WHEEL_SPEEDS, speeds, RECEIPT_NS) == WheelSpeedSample(
        9, (1.0, 2.0, 3.0, 4.0))


@pytest.mark.parametrize('type_', [InputType.FLOAT64, InputType.FLOAT32])
def test_std_torque_is_stamped_at_receipt(type_: InputType) -> None:
    """A Float64 or Float32 torque in N m is taken exactly, stamped with the receipt time."""
    sample = TorqueAdapter(type=type_).adapt(SimpleNamespace(data=-87.25), RECEIPT_NS)
    assert sample == TorqueSample(RECEIPT_NS, -87.25)


def test_torque_in_percent_of_the_reference() -> None:
    """A torque in % is scaled by reference_torque_nm / 100."""
    adapter = TorqueAdapter(type=InputType.FLOAT64, unit=TorqueUnit.PERCENT,
                            reference_torque_nm=400.0)
    assert adapter.adapt(SimpleNamespace(data=25.0), RECEIPT_NS).torque_nm == 100.0


@pytest.mark.parametrize('type_', [InputType.INT8, InputType.INT32, InputType.UINT8])
def test_gear_code_is_the_index_without_a_table(type_: InputType) -> None:
    """Without a table the code is the gear index."""
    assert GearAdapter(type=type_).adapt(SimpleNamespace(data=3), RECEIPT_NS) == GearSample(
        RECEIPT_NS, 3)


def test_gear_table_maps_codes_and_rejects_the_others() -> None:
    """P/R/N/D-style codes go through the table; a code it lacks is a rejection, not a raise."""
    adapter = GearAdapter(type=InputType.UINT8, table={ord('N'): 0, ord('R'): -1, 1: 1})
    assert adapter.adapt(SimpleNamespace(data=ord('R')), 5) == GearSample(5, -1)
    assert adapter.adapt(SimpleNamespace(data=1), 6) == GearSample(6, 1)
    rejected = adapter.adapt(SimpleNamespace(data=ord('P')), 7)
    assert rejected == InputRejection(
        InputName.GEAR, 7, 'gear code 80 is not in inputs.gear.values (codes 1, 78, 82)')


def test_joint_state_is_read_by_joint_name_with_signs() -> None:
    """Joints in any order and among others; each wheel's velocity times its sign."""
    adapter = WheelSpeedAdapter(type=InputType.JOINT_STATE, joint_names=JOINTS,
                                signs=(1, -1, 1, -1))
    message = _joint_state(('steer', 'rr_joint', 'fl_joint', 'rl_joint', 'fr_joint'),
                           (0.3, 14.0, 11.0, 13.0, -12.0))
    assert adapter.adapt(message, RECEIPT_NS) == WheelSpeedSample(
        5_000_000_000, (11.0, 12.0, 13.0, -14.0))


@pytest.mark.parametrize('unit', [*SpeedUnit])
def test_joint_state_units(unit: SpeedUnit) -> None:
    """Each unit converts to rad/s; rim speeds are divided by the tire radius."""
    radius = 0.3302
    per_unit = {SpeedUnit.RADIANS_PER_SECOND: 1.0, SpeedUnit.REVOLUTIONS_PER_MINUTE: math.pi / 30,
                SpeedUnit.KILOMETRES_PER_HOUR: 1 / 3.6 / radius,
                SpeedUnit.METRES_PER_SECOND: 1 / radius,
                SpeedUnit.MILES_PER_HOUR: 0.44704 / radius}[unit]
    adapter = WheelSpeedAdapter(type=InputType.JOINT_STATE, unit=unit, joint_names=JOINTS,
                                tire_radius_m=radius if unit in LINEAR_SPEED_UNITS else None)
    sample = adapter.adapt(_joint_state(JOINTS, (10.0, 20.0, 30.0, 40.0)), RECEIPT_NS)
    assert isinstance(sample, WheelSpeedSample)
    for value, expected in zip(sample.wheel_speeds_radps, (10.0, 20.0, 30.0, 40.0), strict=True):
        assert math.isclose(value, expected * per_unit, rel_tol=1e-15)


def test_a_missing_joint_or_velocity_is_a_rejection() -> None:
    """A joint not named, or a velocity array shorter than the names, is a rejection."""
    adapter = WheelSpeedAdapter(type=InputType.JOINT_STATE, joint_names=JOINTS)
    missing = adapter.adapt(_joint_state(JOINTS[:3], (1.0, 2.0, 3.0)), RECEIPT_NS)
    assert missing == InputRejection(
        InputName.WHEEL_SPEEDS, 5_000_000_000,
        "joint 'rr_joint' (rear_right, inputs.wheel_speeds.joint_names) is not in the "
        'JointState; its joints: fl_joint, fr_joint, rl_joint')
    short = adapter.adapt(_joint_state(JOINTS, (1.0, 2.0)), RECEIPT_NS)
    assert isinstance(short, InputRejection)
    assert short.reason == ("the JointState has 2 velocities for 4 joints: none for "
                            "'rl_joint' (rear_left)")
    empty = adapter.adapt(_joint_state((), (), stamp_ns=0), RECEIPT_NS)
    assert isinstance(empty, InputRejection) and empty.stamp_ns == RECEIPT_NS
    assert empty.reason.endswith('its joints: none')


@pytest.mark.parametrize('build', [
    lambda: TorqueAdapter(type=InputType.INT8),
    lambda: TorqueAdapter(unit=TorqueUnit.PERCENT, reference_torque_nm=100.0),
    lambda: TorqueAdapter(type=InputType.FLOAT64, unit=TorqueUnit.PERCENT),
    lambda: GearAdapter(table={1: 1}),
    lambda: GearAdapter(type=InputType.UINT8, table={-1: 1}),
    lambda: GearAdapter(type=InputType.INT8, table={1: 128}),
    lambda: WheelSpeedAdapter(unit=SpeedUnit.REVOLUTIONS_PER_MINUTE),
    lambda: WheelSpeedAdapter(signs=(1, 1, 1, -1)),
    lambda: WheelSpeedAdapter(type=InputType.JOINT_STATE, unit=SpeedUnit.KILOMETRES_PER_HOUR),
    lambda: WheelSpeedAdapter(type=InputType.JOINT_STATE, joint_names=('a', 'a', 'b', 'c')),
    lambda: WheelSpeedAdapter(type=InputType.JOINT_STATE, signs=(1, 1, 1, 0)),
])
def test_impossible_adapters_are_refused(build: object) -> None:
    """Combinations the config layer never builds raise ValueError at construction."""
    assert callable(build)
    with pytest.raises(ValueError):
        build()


def test_rejections_make_the_outputs_invalid() -> None:
    """A rejected gear code: INVALID until a good one; a rejected JointState: INVALID output."""
    estimator = Estimator(gillespie_rwd())
    estimator.on_input(TorqueSample(0, 100.0))
    estimator.on_input(GearSample(0, 1))
    rolling = WheelSpeedSample(10, (20.0, 20.0, 20.0, 20.0))
    first = estimator.on_input(rolling)
    assert first is not None and first.status is Status.OK
    assert estimator.on_input(InputRejection(InputName.GEAR, 20, 'gear code 80 ...')) is None
    output = estimator.on_input(WheelSpeedSample(30, rolling.wheel_speeds_radps))
    assert output is not None and output.status is Status.INVALID
    assert output.reasons == ('gear: gear code 80 ...',)
    assert output.record.gear == 1  # the last accepted gear stays in use
    rejected = estimator.on_input(InputRejection(InputName.WHEEL_SPEEDS, 40, 'joint missing'))
    assert rejected is not None and rejected.record.stamp_ns == 40
    assert rejected.status is Status.INVALID
    assert estimator.stats[InputName.WHEEL_SPEEDS].rejected == 1
    assert estimator.stats[InputName.GEAR].last_rejection == 'gear code 80 ...'

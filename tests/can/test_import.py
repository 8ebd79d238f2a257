"""``tract import-can``: a drive sent through production DBCs into each log format and back."""

from __future__ import annotations

import json
import math
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from tract_estimator.bag import BagReader
from tract_estimator.can.log_reader import TIMESTAMP_RESOLUTION_S
from tract_estimator.cli.main import main
from tract_estimator.config.estimator_settings import load_settings
from tract_estimator.config.params_file import load_params
from tract_estimator.core.model import VehicleModel

from .cars import (
    CARS,
    DRIVE_BAG,
    DRIVE_PARAMS,
    LOG_SUFFIXES,
    Car,
    DriveMessage,
    drive_frames,
    read_drive,
    write_log,
)
from .tolerances import OUTPUT_FIELDS, Resolution, tolerances

FLOAT_SLACK = 1e-9
"""Relative slack on a half-resolution bound, for the float arithmetic of scale and offset."""


@dataclass(frozen=True, slots=True)
class ReplayOutput:
    """One set of replay outputs, the compared fields by tolerance name."""

    stamp_ns: int
    status: int
    friction_coefficient: float
    cap_active: bool
    values: dict[str, float]


def _stamp(message: Any) -> int:
    return int(message.header.stamp.sec) * 1_000_000_000 + int(message.header.stamp.nanosec)


def read_outputs(bag: Path) -> list[ReplayOutput]:
    """The outputs of a replayed bag, one per wheel-speed message, in order."""
    topics = ['/traction_state', '/wheel_loads', '/torque_cap']
    by_topic: dict[str, list[Any]] = defaultdict(list)
    with BagReader(bag) as reader:
        for message in reader.messages(topics):
            by_topic[message.channel.topic].append(reader.decode(message))
    states, loads, caps = (by_topic[topic] for topic in topics)
    assert len(states) == len(loads) == len(caps)
    outputs = []
    for state, load, cap in zip(states, loads, caps, strict=True):
        slip = list(state.slip_ratio)
        outputs.append(ReplayOutput(
            stamp_ns=_stamp(state), status=int(state.status),
            friction_coefficient=float(state.friction_coefficient), cap_active=bool(cap.active),
            values={'drive_force_n': state.drive_force_n,
                    'traction_limit_n': state.traction_limit_n, 'margin': state.margin,
                    'speed_mps': state.speed_mps, 'accel_mps2': state.accel_mps2,
                    'slip_fl': slip[0], 'slip_fr': slip[1], 'slip_rl': slip[2],
                    'slip_rr': slip[3], 'load_fl': load.front_left, 'load_fr': load.front_right,
                    'load_rl': load.rear_left, 'load_rr': load.rear_right,
                    'torque_cap_nm': cap.max_torque_nm}))
    return outputs


FIXED_FRICTION = '    estimator:\n      friction:\n        mode: fixed\n'
"""Appended to the drive's parameter file: the tolerances below are those of the fixed-mu
model, whose outputs depend smoothly on the inputs. The online friction estimate decides on
thresholds (a spin seen one sample earlier or later), so its replay is compared separately."""


def fixed_friction_params(folder: Path) -> Path:
    """DRIVE_PARAMS with ``estimator.friction.mode: fixed``."""
    path = folder / 'drive_fixed.yaml'
    path.write_text(DRIVE_PARAMS.read_text(encoding='utf-8').rstrip('\n') + '\n'
                    + FIXED_FRICTION, encoding='utf-8')
    return path


def replay(bag: Path, out: Path, params: Path = DRIVE_PARAMS) -> list[ReplayOutput]:
    """``tract replay BAG --params PARAMS --out OUT`` in this process; its outputs."""
    assert main(['replay', str(bag), '--params', str(params), '--out', str(out)]) == 0
    return read_outputs(out)


def import_can(log: Path, dbc: Path, signal_map: Path, out: Path,
               capsys: pytest.CaptureFixture[str], *extra: str) -> tuple[int, dict[str, Any]]:
    """Run ``tract import-can ... --json``; the exit code and the summary (empty on error)."""
    code = main(['import-can', str(log), '--dbc', str(dbc), '--map', str(signal_map),
                 '--out', str(out), '--json', *extra])
    captured = capsys.readouterr()
    return code, json.loads(captured.out) if code == 0 else {'stderr': captured.err}


@pytest.fixture(scope='module')
def drive() -> list[DriveMessage]:
    """The inputs of bags/rwd_wet_open.mcap."""
    return read_drive(DRIVE_BAG)


@pytest.fixture(scope='module')
def native_outputs(tmp_path_factory: pytest.TempPathFactory) -> list[ReplayOutput]:
    """``tract replay`` of the native bag with the fixed mu."""
    folder = tmp_path_factory.mktemp('native')
    return replay(DRIVE_BAG, folder / 'replayed.mcap', fixed_friction_params(folder))


@pytest.fixture(scope='module')
def native_online(tmp_path_factory: pytest.TempPathFactory) -> list[ReplayOutput]:
    """``tract replay`` of the native bag with the online friction estimate."""
    return replay(DRIVE_BAG, tmp_path_factory.mktemp('online') / 'replayed.mcap')


def _by_input(messages: list[DriveMessage]) -> dict[str, list[DriveMessage]]:
    grouped: dict[str, list[DriveMessage]] = defaultdict(list)
    for message in messages:
        grouped[message.input].append(message)
    return grouped


def _native_operating_points(drive: list[DriveMessage]
                             ) -> list[tuple[float, int, tuple[float, float, float, float]]]:
    """Torque, gear and wheel speeds the estimator uses at each wheel-speed message."""
    torque, gear = 0.0, 0
    points = []
    for message in drive:
        if message.input == 'engine_torque':
            assert isinstance(message.value, float)
            torque = message.value
        elif message.input == 'gear':
            assert isinstance(message.value, int)
            gear = message.value
        else:
            assert isinstance(message.value, tuple)
            points.append((torque, gear, message.value))
    return points


def _check_inputs(car: Car, native: list[DriveMessage], imported: list[DriveMessage],
                  stamp_tolerance_ns: float) -> None:
    """Each imported input within half its resolution of the native one, stamps kept."""
    native_inputs, imported_inputs = _by_input(native), _by_input(imported)
    assert sorted(imported_inputs) == sorted(native_inputs)
    half_torque = car.torque_resolution_nm / 2 * (1 + FLOAT_SLACK)
    half_speed = car.speed_resolution_radps / 2 * (1 + FLOAT_SLACK)
    for name, expected in native_inputs.items():
        actual = imported_inputs[name]
        assert len(actual) == len(expected), name
        for got, want in zip(actual, expected, strict=True):
            assert abs(got.stamp_ns - want.stamp_ns) <= stamp_tolerance_ns, (name, got, want)
            if name == 'engine_torque':
                assert isinstance(got.value, float) and isinstance(want.value, float)
                assert abs(got.value - want.value) <= half_torque, (got, want)
            elif name == 'gear':
                assert got.value == want.value
            else:
                assert isinstance(got.value, tuple) and isinstance(want.value, tuple)
                for got_speed, want_speed in zip(got.value, want.value, strict=True):
                    assert abs(got_speed - want_speed) <= half_speed, (got, want)


def _check_replay(car: Car, drive: list[DriveMessage], native: list[ReplayOutput],
                  imported: list[ReplayOutput], stamp_tolerance_ns: float) -> None:
    """The replay of the import equals the native one within tolerances from the resolution."""
    model = VehicleModel.from_params(load_params(DRIVE_PARAMS))
    floor = load_settings(DRIVE_PARAMS).slip_speed_floor_mps
    resolution = Resolution(torque_nm=car.torque_resolution_nm / 2,
                            wheel_speed_radps=car.speed_resolution_radps / 2)
    points = _native_operating_points(drive)
    assert len(imported) == len(native) == len(points)
    for index, (got, want, point) in enumerate(zip(imported, native, points, strict=True)):
        torque, gear, speeds = point
        allowed = tolerances(model, torque_nm=torque, gear=gear, wheel_speeds_radps=speeds,
                             resolution=resolution, slip_speed_floor_mps=floor)
        assert abs(got.stamp_ns - want.stamp_ns) <= stamp_tolerance_ns
        assert got.status == want.status, index
        assert got.friction_coefficient == want.friction_coefficient
        for name in OUTPUT_FIELDS:
            expected, actual = want.values[name], got.values[name]
            if math.isinf(expected):
                assert actual == expected, (index, name)
            else:
                assert abs(actual - expected) <= allowed[name], (
                    index, name, actual, expected, allowed[name])
        cap = want.values['torque_cap_nm']
        near_cap = abs(torque - cap) <= resolution.torque_nm + allowed['torque_cap_nm']
        assert got.cap_active == want.cap_active or near_cap, index


@pytest.mark.parametrize('suffix', LOG_SUFFIXES)
@pytest.mark.parametrize('car_name', sorted(CARS))
def test_drive_through_each_format_replays_as_the_native_bag(
        car_name: str, suffix: str, tmp_path: Path, drive: list[DriveMessage],
        native_outputs: list[ReplayOutput], capsys: pytest.CaptureFixture[str]) -> None:
    """Inputs within half a resolution step, stamps kept, and the replay equal to the native."""
    car = CARS[car_name]()
    dbc, signal_map = car.write_files(tmp_path)
    frames = list(drive_frames(car, drive))
    log = write_log(tmp_path / f'drive{suffix}', frames)
    out = tmp_path / 'imported.mcap'
    code, summary = import_can(log, dbc, signal_map, out, capsys, '--params', str(DRIVE_PARAMS))
    assert code == 0, summary
    assert summary['frames_read'] == summary['frames_decoded'] == len(frames)
    assert summary['unknown_frames'] == summary['decode_errors'] == 0
    assert summary['malformed_lines'] == 0
    counts = _by_input(drive)
    assert summary['messages'] == {name: len(counts[name])
                                   for name in ('engine_torque', 'gear', 'wheel_speeds')}
    stamp_tolerance_ns = TIMESTAMP_RESOLUTION_S[suffix] * 1e9
    imported = read_drive(out)
    _check_inputs(car, drive, imported, stamp_tolerance_ns)
    replayed = replay(out, tmp_path / 'replayed.mcap', fixed_friction_params(tmp_path))
    _check_replay(car, drive, native_outputs, replayed, stamp_tolerance_ns)


@pytest.mark.parametrize('car_name', sorted(CARS))
def test_the_online_estimate_sees_the_same_road_through_can(
        car_name: str, tmp_path: Path, drive: list[DriveMessage],
        native_online: list[ReplayOutput], capsys: pytest.CaptureFixture[str]) -> None:
    """Online friction from the imported bag: the same spin found, mu within 5 % throughout."""
    car = CARS[car_name]()
    dbc, signal_map = car.write_files(tmp_path)
    log = write_log(tmp_path / 'drive.log', list(drive_frames(car, drive)))
    out = tmp_path / 'imported.mcap'
    code, summary = import_can(log, dbc, signal_map, out, capsys, '--params', str(DRIVE_PARAMS))
    assert code == 0, summary
    replayed = replay(out, tmp_path / 'replayed.mcap')
    assert len(replayed) == len(native_online)
    assert any(want.friction_coefficient < 0.9 * native_online[0].friction_coefficient
               for want in native_online)  # the native replay identifies a lower mu
    for got, want in zip(replayed, native_online, strict=True):
        assert got.friction_coefficient == pytest.approx(want.friction_coefficient, rel=0.05)


def test_imported_bag_is_rosbag2_compatible(tmp_path: Path, drive: list[DriveMessage],
                                            capsys: pytest.CaptureFixture[str]) -> None:
    """The rosbags library reads the three topics and types; each log time is the stamp."""
    from rosbags.highlevel import AnyReader

    car = CARS['toyota']()
    dbc, signal_map = car.write_files(tmp_path)
    log = write_log(tmp_path / 'drive.log', list(drive_frames(car, drive[:300])))
    out = tmp_path / 'imported.mcap'
    code, _ = import_can(log, dbc, signal_map, out, capsys, '--params', str(DRIVE_PARAMS),
                         '--namespace', '/car1')
    assert code == 0
    with AnyReader([out]) as reader:
        topics = {connection.topic: connection.msgtype for connection in reader.connections}
        assert topics == {'/car1/engine_torque': 'tract_estimator_msgs/msg/EngineTorque',
                          '/car1/gear': 'tract_estimator_msgs/msg/GearState',
                          '/car1/wheel_speeds': 'tract_estimator_msgs/msg/WheelSpeeds'}
        checked = 0
        for connection, log_time_ns, raw in reader.messages():
            message: Any = reader.deserialize(raw, connection.msgtype)
            assert _stamp(message) == log_time_ns
            assert message.header.frame_id == 'base_link'
            checked += 1
    assert checked == 300

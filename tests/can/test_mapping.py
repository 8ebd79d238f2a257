"""The signal map: conversions compiled from it, and one-line errors for every bad entry."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from tract_estimator.can import (
    CanMapError,
    SpeedUnit,
    TireRadius,
    TorqueUnit,
    load_signal_map,
)
from tract_estimator.core.units import METRE_PER_SECOND_PER_MPH

from .cars import SANTA_FE_MAP, TOYOTA_MAP, santa_fe, toyota

RADIUS = TireRadius(0.3302, 'vehicle.tire_radius_m of test.yaml')


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / 'map.yaml'
    path.write_text(text, encoding='utf-8')
    return path


def _edited(base: str, edit: dict[str, object]) -> str:
    """``base`` (YAML) with the dotted keys of ``edit`` set (None removes a key)."""
    document = yaml.safe_load(base)
    for dotted, value in edit.items():
        *parents, last = dotted.split('.')
        node = document
        for parent in parents:
            node = node[parent]
        if value is None:
            del node[last]
        else:
            node[last] = value
    return yaml.safe_dump(document, sort_keys=False)


def test_toyota_map_compiles_to_the_dbc_frames_and_si_factors(tmp_path: Path) -> None:
    """Frames by name and by id, km/h through the tire radius, N m as is."""
    signal_map = load_signal_map(_write(tmp_path, TOYOTA_MAP), toyota().database(),
                                 vehicle_tire_radius=RADIUS)
    assert signal_map.engine_torque.frame.arbitration_id == 0x2C1
    assert signal_map.engine_torque.to_si(123.0) == 123.0
    assert signal_map.gear.frame_name == 'GEAR_PACKET'
    assert dict(signal_map.gear.by_name) == {f'S{index}': index for index in range(1, 7)}
    assert [wheel.signal for wheel in signal_map.wheel_speeds] == [
        'WHEEL_SPEED_FL', 'WHEEL_SPEED_FR', 'WHEEL_SPEED_RL', 'WHEEL_SPEED_RR']
    for wheel in signal_map.wheel_speeds:
        assert wheel.to_si(36.0) == pytest.approx(10.0 / 0.3302, rel=1e-12)
    assert signal_map.tire_radius == RADIUS
    assert signal_map.frame_id == 'base_link'
    assert len(signal_map.frames) == 3


def test_percent_torque_uses_the_reference_and_the_map_radius_wins(tmp_path: Path) -> None:
    """Torque in % of reference_torque_nm; tire_radius_m of the map over the vehicle's."""
    signal_map = load_signal_map(_write(tmp_path, SANTA_FE_MAP), santa_fe().database(),
                                 vehicle_tire_radius=TireRadius(0.5, 'elsewhere'))
    assert signal_map.engine_torque.unit == TorqueUnit.PERCENT
    assert signal_map.engine_torque.to_si(50.0) == pytest.approx(200.0)
    assert signal_map.tire_radius is not None
    assert signal_map.tire_radius.radius_m == 0.3302
    assert 'tire_radius_m of' in signal_map.tire_radius.source
    assert {wheel.frame_name for wheel in signal_map.wheel_speeds} == {'ESP_WheelSpeed',
                                                                       'ABS_WheelSpeed'}
    assert dict(signal_map.gear.by_name) == {'1': 1, '2': 2, '3': 3, '4': 4, 'N': 0, 'R': -1}


@pytest.mark.parametrize('unit', [*SpeedUnit])
def test_every_speed_unit_converts_to_rad_per_s(tmp_path: Path, unit: SpeedUnit) -> None:
    """One unit of each speed unit in rad/s, with sign, extra scale and offset applied."""
    per_unit = {SpeedUnit.RADIANS_PER_SECOND: 1.0, SpeedUnit.REVOLUTIONS_PER_MINUTE: math.pi / 30,
                SpeedUnit.KILOMETRES_PER_HOUR: 1 / 3.6 / 0.3302,
                SpeedUnit.METRES_PER_SECOND: 1 / 0.3302,
                SpeedUnit.MILES_PER_HOUR: METRE_PER_SECOND_PER_MPH / 0.3302}[unit]
    text = _edited(TOYOTA_MAP, {'wheel_speeds.unit': unit.value,
                                'wheel_speeds.rear_right': {'signal': 'WHEEL_SPEED_RR',
                                                            'sign': -1, 'scale': 2.0,
                                                            'offset': 1.0}})
    signal_map = load_signal_map(_write(tmp_path, text), toyota().database(),
                                 vehicle_tire_radius=RADIUS)
    assert signal_map.wheel_speeds[0].to_si(3.0) == pytest.approx(3.0 * per_unit, rel=1e-12)
    assert signal_map.wheel_speeds[3].to_si(3.0) == pytest.approx(-(2.0 * 3.0 + 1.0) * per_unit,
                                                                  rel=1e-12)


def test_rotational_units_need_no_tire_radius(tmp_path: Path) -> None:
    """rad/s and rpm load without any radius; the map then records none."""
    text = _edited(TOYOTA_MAP, {'wheel_speeds.unit': 'rpm'})
    signal_map = load_signal_map(_write(tmp_path, text), toyota().database())
    assert signal_map.tire_radius is None


ERRORS = [
    pytest.param({'gear': None}, 'gear: missing; the map needs engine_torque, gear, '
                 'wheel_speeds', id='missing-input'),
    pytest.param({'engine_torque.frame': 'GAS_PEDL'},
                 "engine_torque.frame: 'GAS_PEDL' is not a frame of toyota.dbc; closest: "
                 'GAS_PEDAL', id='unknown-frame'),
    pytest.param({'engine_torque.frame': 0x7FF},
                 'engine_torque.frame: no frame of toyota.dbc has id 0x7FF', id='unknown-id'),
    pytest.param({'engine_torque.signal': 'TORQUE'},
                 "engine_torque.signal: 'TORQUE' is not a signal of frame GAS_PEDAL (0x2C1); "
                 'signals: GAS_RELEASED, ETQLVSC, ETQREAL, ETQISC, GAS_PEDAL, CHECKSUM',
                 id='unknown-signal'),
    pytest.param({'gear.values': {'S1': 1, 'S7': 7}},
                 "gear.values.S7: 'S7' is not a value name of GEAR_PACKET.SPORT_GEAR; values: "
                 'S1 (1), S2 (2), S3 (3), S4 (4), S5 (5), S6 (6)', id='unknown-choice'),
    pytest.param({'gear.values': {9: 1}},
                 'gear.values.9: code 9 is outside the values of GEAR_PACKET.SPORT_GEAR '
                 '(3 bits: 0..7)', id='code-out-of-range'),
    pytest.param({'gear.values': {'S1': 'first'}},
                 "gear.values.S1: 'first' must be a gear index, an integer", id='bad-gear-index'),
    pytest.param({'gear.values': None},
                 'gear.values: missing; GEAR_PACKET.SPORT_GEAR has DBC values (S1 (1)',
                 id='enumeration-without-table'),
    pytest.param({'engine_torque.unti': 'N*m'},
                 'engine_torque.unti: unknown key; allowed: frame, signal, unit, '
                 'reference_torque_nm, scale, offset', id='unknown-key'),
    pytest.param({'wheel_speeds.unit': 'kmh'},
                 "wheel_speeds.unit: 'kmh' is not a speed unit; allowed: rad/s, rpm, km/h, "
                 'm/s, mph', id='unknown-speed-unit'),
    pytest.param({'engine_torque.unit': 'Nm'},
                 "engine_torque.unit: 'Nm' is not a torque unit; allowed: N*m, %",
                 id='unknown-torque-unit'),
    pytest.param({'engine_torque.unit': '%'},
                 "engine_torque.reference_torque_nm: missing; unit '%' needs the torque",
                 id='percent-without-reference'),
    pytest.param({'engine_torque.reference_torque_nm': 300.0},
                 "engine_torque.reference_torque_nm: only with unit '%'",
                 id='reference-without-percent'),
    pytest.param({'wheel_speeds.rear_left': {'signal': 'WHEEL_SPEED_RL', 'sign': 2}},
                 'wheel_speeds.rear_left.sign: 2 must be 1 or -1', id='bad-sign'),
    pytest.param({'wheel_speeds.front_right': None},
                 'wheel_speeds.front_right: missing; wheel_speeds needs front_left, '
                 'front_right, rear_left, rear_right', id='missing-wheel'),
    pytest.param({'wheel_speeds.frame': None},
                 'wheel_speeds.front_left.frame: missing: give it here or as '
                 'wheel_speeds.frame', id='missing-wheel-frame'),
    pytest.param({'tire_radius_m': 330.2}, 'tire_radius_m: 330.2 must be in (0, 5] m',
                 id='radius-in-mm'),
    pytest.param({'engine_torque.scale': 'x'}, "engine_torque.scale: 'x' must be a finite "
                 'number', id='bad-scale'),
    pytest.param({'frame_id': 7}, 'frame_id: 7 must be a string', id='bad-frame-id'),
    pytest.param({'speeds': {}}, 'speeds: unknown key; allowed: tire_radius_m, frame_id, '
                 'engine_torque, gear, wheel_speeds', id='unknown-top-key'),
]


@pytest.mark.parametrize(('edit', 'expected'), ERRORS)
def test_bad_map_entry_is_one_line_naming_file_key_and_allowed(
        tmp_path: Path, edit: dict[str, object], expected: str) -> None:
    """Each bad entry: CanMapError, one line, the map's path, the key and what is allowed."""
    path = _write(tmp_path, _edited(TOYOTA_MAP, edit))
    with pytest.raises(CanMapError) as caught:
        load_signal_map(path, toyota().database(), database_name='toyota.dbc',
                        vehicle_tire_radius=RADIUS)
    message = str(caught.value)
    assert '\n' not in message
    assert message.startswith(f'{path}: ')
    assert expected in message


def test_linear_unit_without_any_radius_says_where_to_give_it(tmp_path: Path) -> None:
    """km/h without --params nor tire_radius_m: the error names both ways to set it."""
    with pytest.raises(CanMapError, match=r"wheel_speeds.unit: 'km/h' needs the tire radius: "
                                          r'give --params FILE \(vehicle.tire_radius_m\) or '
                                          'tire_radius_m in the map'):
        load_signal_map(_write(tmp_path, TOYOTA_MAP), toyota().database())


@pytest.mark.parametrize(('text', 'expected'), [
    pytest.param('engine_torque: [1\n', 'not valid YAML at line 2', id='not-yaml'),
    pytest.param('- 1\n- 2\n', 'the map must be a YAML mapping', id='a-list'),
    pytest.param('', 'the map must be a YAML mapping', id='empty'),
])
def test_unreadable_map_files(tmp_path: Path, text: str, expected: str) -> None:
    """A map that is not a YAML mapping is refused in one line."""
    with pytest.raises(CanMapError, match=expected):
        load_signal_map(_write(tmp_path, text), toyota().database())


def test_missing_map_file(tmp_path: Path) -> None:
    """A map path that does not exist."""
    with pytest.raises(CanMapError, match='no such map file'):
        load_signal_map(tmp_path / 'nope.yaml', toyota().database())

"""The frame decoder on production DBCs: the fresh-set rule, gear tables, what it counts."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cantools
import opendbc
import pytest
from cantools.database.can import Database

from tract_estimator.can import InputDecoder, TireRadius, load_signal_map
from tract_estimator.runtime import GearSample, InputName, TorqueSample, WheelSpeedSample

from .cars import FORD_MAP, SANTA_FE_MAP, TIRE_RADIUS_M, ford, santa_fe

BMW_MAP = """\
# BMW E9x: the gear as a number (raw - 4), no value table
engine_torque: {frame: EngineAndBrake, signal: EngineTorque}
gear: {frame: TransmissionDataDisplay, signal: GearAct}
wheel_speeds:
  frame: WheelSpeeds
  unit: km/h
  front_left: Wheel_FL
  front_right: Wheel_FR
  rear_left: Wheel_RL
  rear_right: Wheel_RR
"""

_RADIUS = TireRadius(TIRE_RADIUS_M, 'test')


def _opendbc(name: str) -> Database:
    database = cantools.database.load_file(Path(opendbc.DBC_PATH) / name, strict=False)
    assert isinstance(database, Database)
    return database


def _decoder(tmp_path: Path, map_text: str, database: Database) -> InputDecoder:
    path = tmp_path / 'map.yaml'
    path.write_text(map_text, encoding='utf-8')
    return InputDecoder(load_signal_map(path, database, vehicle_tire_radius=_RADIUS), database)


class _Bus:
    """Encodes frames of one DBC by name and feeds them to a decoder."""

    def __init__(self, database: Database, decoder: InputDecoder) -> None:
        self.database = database
        self.decoder = decoder

    def send(self, frame_name: str, stamp_ns: int, **values: Any) -> list[Any]:
        frame = self.database.get_message_by_name(frame_name)
        data = frame.encode({signal.name: signal.offset for signal in frame.signals} | values,
                            strict=False)
        return self.decoder.feed(arbitration_id=frame.frame_id,
                                 is_extended=frame.is_extended_frame, data=data,
                                 stamp_ns=stamp_ns)


def test_wheel_speeds_from_two_frames_come_once_per_fresh_set(tmp_path: Path) -> None:
    """Fronts and rears in two frames: one sample when both arrived, stamped at the later."""
    car = santa_fe()
    database = car.database()
    bus = _Bus(database, _decoder(tmp_path, SANTA_FE_MAP, database))
    front = {'FrontLeftWheelSpeed': 36.0, 'FrontRightWheelSpeed': 36.0}
    rear = {'RearLeftWheelSpeed': 72.0, 'RearRightWheelSpeed': 18.0}
    assert bus.send('ESP_WheelSpeed', 100, **front, **rear) == []
    [sample] = bus.send('ABS_WheelSpeed', 200, **front, **rear)
    assert isinstance(sample, WheelSpeedSample)
    assert sample.stamp_ns == 200
    assert sample.wheel_speeds_radps == pytest.approx(
        tuple(speed / 3.6 / TIRE_RADIUS_M for speed in (36.0, 36.0, 72.0, 18.0)))
    # The rears again, without new fronts: not a fresh set.
    assert bus.send('ABS_WheelSpeed', 300, **front, **rear) == []
    [later] = bus.send('ESP_WheelSpeed', 400, FrontLeftWheelSpeed=40.0,
                       FrontRightWheelSpeed=40.0)
    assert later.stamp_ns == 400
    assert later.wheel_speeds_radps[0] == pytest.approx(40.0 / 3.6 / TIRE_RADIUS_M)
    assert later.wheel_speeds_radps[2] == pytest.approx(72.0 / 3.6 / TIRE_RADIUS_M)
    counts = bus.decoder.counts
    assert counts.messages[InputName.WHEEL_SPEEDS] == 2
    assert counts.decoded == counts.frames == 4


def test_percent_torque_and_gear_names_with_neutral_and_reverse(tmp_path: Path) -> None:
    """Torque in % of the reference; CurrentGear N and R are gears 0 and -1."""
    database = santa_fe().database()
    bus = _Bus(database, _decoder(tmp_path, SANTA_FE_MAP, database))
    [torque] = bus.send('ECU_Data1', 5, Torque=25.0)
    assert isinstance(torque, TorqueSample)
    assert torque.torque_nm == pytest.approx(100.0)
    gears = [bus.send('TCU_Data', stamp, CurrentGear=code)[0]
             for stamp, code in enumerate(['1', '4', 'N', 'R'])]
    assert all(isinstance(gear, GearSample) for gear in gears)
    assert [gear.gear for gear in gears] == [1, 4, 0, -1]


def test_unknown_gear_codes_are_skipped_and_counted_by_code(tmp_path: Path) -> None:
    """A code the map does not list, named or not, produces no gear and is counted."""
    database = ford().database()
    bus = _Bus(database, _decoder(tmp_path, FORD_MAP, database))
    assert bus.send('PowertrainData_10', 1, GearPos_D_Actl='Unknown') == []
    assert bus.send('PowertrainData_10', 2, GearPos_D_Actl='Seventh') == []
    assert bus.send('PowertrainData_10', 3, GearPos_D_Actl='Unknown') == []
    [gear] = bus.send('PowertrainData_10', 4, GearPos_D_Actl='Reverse')
    assert gear.gear == -1
    counts = bus.decoder.counts
    assert dict(counts.gear_codes_skipped) == {'Unknown': 2, 'Seventh': 1}
    assert counts.messages[InputName.GEAR] == 1


def test_fault_codes_of_a_wheel_speed_hold_back_the_set(tmp_path: Path) -> None:
    """A wheel whose value is the DBC's "Fault" code is not used, nor is the incomplete set."""
    database = ford().database()
    bus = _Bus(database, _decoder(tmp_path, FORD_MAP, database))
    good = {'WhlFl_W_Meas': 10.0, 'WhlFr_W_Meas': 10.0, 'WhlRl_W_Meas': 11.0,
            'WhlRr_W_Meas': 12.0}
    assert len(bus.send('WheelSpeed', 1, **good)) == 1
    assert bus.send('WheelSpeed', 2, **(good | {'WhlRr_W_Meas': 'Fault'})) == []
    [sample] = bus.send('WheelSpeed', 3, **(good | {'WhlRr_W_Meas': 13.0}))
    assert sample.wheel_speeds_radps == pytest.approx((10.0, 10.0, 11.0, 13.0))
    assert dict(bus.decoder.counts.unavailable) == {'WheelSpeed.WhlRr_W_Meas': 1}
    assert 'WheelSpeed.WhlRr_W_Meas' in bus.decoder.last_value_ns


def test_raw_codes_and_names_may_mix_in_one_table(tmp_path: Path) -> None:
    """Santa Fe CurrentGear by raw code (7 is "R") and by name in one table."""
    database = santa_fe().database()
    text = SANTA_FE_MAP.replace("values: {'1': 1, '2': 2, '3': 3, '4': 4, N: 0, R: -1}",
                                "values: {1: 1, 2: 2, 3: 3, 4: 4, N: 0, 7: -1}")
    assert text != SANTA_FE_MAP
    bus = _Bus(database, _decoder(tmp_path, text, database))
    gears = [bus.send('TCU_Data', stamp, CurrentGear=code)[0].gear
             for stamp, code in enumerate(['1', '3', 'R', 'N'])]
    assert gears == [1, 3, -1, 0]


def test_numeric_gear_without_table_is_the_dbc_value(tmp_path: Path) -> None:
    """BMW GearAct (raw - 4): whole values in -1..127 are gears, the rest skipped."""
    database = _opendbc('bmw_e9x_e8x.dbc')
    bus = _Bus(database, _decoder(tmp_path, BMW_MAP, database))
    produced = [bus.send('TransmissionDataDisplay', stamp, GearAct=value)
                for stamp, value in enumerate([1.0, 6.0, 0.0, -1.0, -4.0])]
    assert [[sample.gear for sample in samples] for samples in produced] == [
        [1], [6], [0], [-1], []]
    assert dict(bus.decoder.counts.gear_codes_skipped) == {'-4': 1}


def test_frames_the_map_cannot_use_are_counted_by_kind(tmp_path: Path) -> None:
    """Unknown ids, DBC frames the map does not read, short frames, remote and error frames."""
    database = ford().database()
    decoder = _decoder(tmp_path, FORD_MAP, database)
    wheel = database.get_message_by_name('WheelSpeed')
    unused = database.get_message_by_name('EngineData_6')
    assert decoder.feed(arbitration_id=0x7F0, is_extended=False, data=bytes(8), stamp_ns=1) == []
    assert decoder.feed(arbitration_id=wheel.frame_id, is_extended=True, data=bytes(8),
                        stamp_ns=2) == []
    assert decoder.feed(arbitration_id=unused.frame_id, is_extended=False, data=bytes(8),
                        stamp_ns=3) == []
    assert decoder.feed(arbitration_id=wheel.frame_id, is_extended=False, data=bytes(3),
                        stamp_ns=4) == []
    assert decoder.feed(arbitration_id=wheel.frame_id, is_extended=False, data=b'',
                        stamp_ns=5, is_remote=True) == []
    assert decoder.feed(arbitration_id=0, is_extended=False, data=b'', stamp_ns=6,
                        is_error=True) == []
    counts = decoder.counts
    assert (counts.frames, counts.unknown, counts.not_mapped, counts.decode_errors,
            counts.skipped_frames, counts.decoded) == (6, 2, 1, 1, 2, 0)
    assert counts.last_decode_error.startswith('WheelSpeed (0x217), 3 bytes: ')
    assert sum(counts.messages.values()) == 0

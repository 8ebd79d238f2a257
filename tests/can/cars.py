"""Production DBCs from opendbc, signal maps for them, and a simulated drive sent through them.

Three cars, each a real DBC of the ``opendbc`` package:

* **Toyota** (``toyota_nodsu_pt_generated``, made by opendbc's own generator from its Toyota
  sources): ``WHEEL_SPEEDS`` in km/h with scale 0.01 and offset -67.67, the real engine torque
  ``GAS_PEDAL.ETQREAL`` [N m, 1/32 resolution], and the gear from the enumeration
  ``GEAR_PACKET.SPORT_GEAR`` (S1..S6), all four wheels in one frame.
* **Santa Fe** (``hyundai_santafe_2007.dbc``): the torque as a percentage
  (``ECU_Data1.Torque``, 0.390625 %), the gear enumeration ``TCU_Data.CurrentGear``
  (1..4, N, R), and the wheel speeds in km/h (scale 0.125, no offset) from two frames: the
  fronts from ``ESP_WheelSpeed``, the rears from ``ABS_WheelSpeed``.

* **Ford** (``ford_lincoln_base_pt.dbc``): the transmission-input torque
  ``VehicleOperatingModes.TrnAin_Tq_Actl`` [N m, offset -500], the gear enumeration
  ``PowertrainData_10.GearPos_D_Actl`` (First..Tenth, Neutral, Reverse, Unknown), and the wheel
  speeds in rad/s in ``WheelSpeed``, with "Fault" and "Unknown" codes at the top of their range.

No single opendbc DBC has an offset wheel-speed frame in km/h, a torque signal and a numbered
gear enumeration with neutral and reverse; the three together cover all of it.

The drive is the input stream of a committed bag read with the project's BagReader; each input
message becomes the frame(s) that carry it, at the message's stamp, and python-can's writers
put them into a log of each format.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import can
import cantools
import opendbc
from cantools.database.can import Database

from tract_estimator.bag import BagReader

REPO_ROOT = Path(__file__).resolve().parents[2]
DRIVE_BAG = REPO_ROOT / 'bags' / 'rwd_wet_open.mcap'
DRIVE_PARAMS = REPO_ROOT / 'bags' / 'gillespie_rwd_wet.yaml'
TIRE_RADIUS_M = 0.3302
"""vehicle.tire_radius_m of :data:`DRIVE_PARAMS`."""

SANTA_FE_REFERENCE_TORQUE_NM = 400.0
"""What 100 % torque stands for in the Santa Fe map (the drive peaks at 260 N m)."""

LOG_SUFFIXES = ('.log', '.asc', '.blf', '.trc')

EXAMPLES = REPO_ROOT / 'examples' / 'can'
TOYOTA_MAP = (EXAMPLES / 'toyota_map.yaml').read_text(encoding='utf-8')
FORD_MAP = (EXAMPLES / 'ford_map.yaml').read_text(encoding='utf-8')
SANTA_FE_MAP = (EXAMPLES / 'santa_fe_map.yaml').read_text(encoding='utf-8')
"""The maps of ``examples/can/`` (those ``docs/inputs.md`` shows)."""


@dataclass(frozen=True, slots=True)
class DriveMessage:
    """One input message of the drive: its input, stamp [ns] and value."""

    input: str
    stamp_ns: int
    value: float | int | tuple[float, float, float, float]


def read_drive(bag: Path = DRIVE_BAG, seconds: float | None = None) -> list[DriveMessage]:
    """The input messages of ``bag`` in log-time order (the first ``seconds`` only if given)."""
    messages: list[DriveMessage] = []
    with BagReader(bag) as reader:
        start: int | None = None
        for message in reader.messages(['/engine_torque', '/gear', '/wheel_speeds']):
            decoded: Any = reader.decode(message)
            stamp_ns = decoded.header.stamp.sec * 1_000_000_000 + decoded.header.stamp.nanosec
            start = stamp_ns if start is None else start
            if seconds is not None and stamp_ns - start > seconds * 1e9:
                break
            topic = message.channel.topic.lstrip('/')
            if topic == 'engine_torque':
                value: float | int | tuple[float, float, float, float] = decoded.torque_nm
            elif topic == 'gear':
                value = int(decoded.gear)
            else:
                value = (decoded.front_left, decoded.front_right, decoded.rear_left,
                         decoded.rear_right)
            messages.append(DriveMessage(topic, stamp_ns, value))
    return messages


def _kmh(speed_radps: float) -> float:
    return speed_radps * TIRE_RADIUS_M * 3.6


@dataclass(frozen=True)
class Car:
    """A DBC, a map for it, and how each input message becomes frames.

    Attributes:
        name: Short name (test ids).
        dbc_name: File name the DBC is written under.
        dbc_text: The DBC.
        map_text: The signal map (YAML).
        torque_resolution_nm: Resolution of the torque as mapped [N m].
        speed_resolution_radps: Resolution of a wheel speed as mapped [rad/s].
        encode: Input message -> the frames (name, physical values) that carry it.
    """

    name: str
    dbc_name: str
    dbc_text: str
    map_text: str
    torque_resolution_nm: float
    speed_resolution_radps: float
    encode: Callable[[DriveMessage], list[tuple[str, dict[str, Any]]]]

    def database(self) -> Database:
        """The DBC, loaded as the importer loads it (not strict); parsed once per text."""
        return _parsed(self.dbc_text)

    def write_files(self, directory: Path) -> tuple[Path, Path]:
        """Write the DBC and the map into ``directory``; return their paths."""
        dbc = directory / self.dbc_name
        dbc.write_text(self.dbc_text, encoding='utf-8')
        signal_map = directory / f'{self.name}_map.yaml'
        signal_map.write_text(self.map_text, encoding='utf-8')
        return dbc, signal_map


@functools.lru_cache(maxsize=8)
def _parsed(dbc_text: str) -> Database:
    database = cantools.database.load_string(dbc_text, database_format='dbc', strict=False)
    assert isinstance(database, Database)
    return database


def _toyota_frames(message: DriveMessage) -> list[tuple[str, dict[str, Any]]]:
    if message.input == 'engine_torque':
        return [('GAS_PEDAL', {'ETQREAL': message.value})]
    if message.input == 'gear':
        return [('GEAR_PACKET', {'GEAR': 'S', 'SPORT_GEAR': f'S{message.value}',
                                 'SPORT_GEAR_ON': 'on'})]
    assert isinstance(message.value, tuple)
    front_left, front_right, rear_left, rear_right = (_kmh(speed) for speed in message.value)
    return [('WHEEL_SPEEDS', {'WHEEL_SPEED_FL': front_left, 'WHEEL_SPEED_FR': front_right,
                              'WHEEL_SPEED_RL': rear_left, 'WHEEL_SPEED_RR': rear_right})]


_SANTA_FE_GEARS = {1: '1', 2: '2', 3: '3', 4: '4', 0: 'N', -1: 'R'}


def _santa_fe_frames(message: DriveMessage) -> list[tuple[str, dict[str, Any]]]:
    if message.input == 'engine_torque':
        assert isinstance(message.value, float)
        return [('ECU_Data1', {'Torque': 100.0 * message.value / SANTA_FE_REFERENCE_TORQUE_NM})]
    if message.input == 'gear':
        assert isinstance(message.value, int)
        return [('TCU_Data', {'CurrentGear': _SANTA_FE_GEARS[message.value],
                              'SelectorPosition': 'D'})]
    assert isinstance(message.value, tuple)
    front_left, front_right, rear_left, rear_right = (_kmh(speed) for speed in message.value)
    speeds = {'FrontLeftWheelSpeed': front_left, 'FrontRightWheelSpeed': front_right,
              'RearLeftWheelSpeed': rear_left, 'RearRightWheelSpeed': rear_right}
    return [('ESP_WheelSpeed', speeds), ('ABS_WheelSpeed', speeds)]


FORD_GEARS = {0: 'Neutral', 1: 'First', 2: 'Second', 3: 'Third', 4: 'Fourth', 5: 'Fifth',
              6: 'Sixth', -1: 'Reverse'}
"""Gear index -> value name of the Ford's ``GearPos_D_Actl``."""


def _ford_frames(message: DriveMessage) -> list[tuple[str, dict[str, Any]]]:
    if message.input == 'engine_torque':
        return [('VehicleOperatingModes', {'TrnAin_Tq_Actl': message.value,
                                           'TrnAinTq_D_Qf': 'OK'})]
    if message.input == 'gear':
        assert isinstance(message.value, int)
        return [('PowertrainData_10', {'GearPos_D_Actl': FORD_GEARS[message.value]})]
    assert isinstance(message.value, tuple)
    front_left, front_right, rear_left, rear_right = message.value
    return [('WheelSpeed', {'WhlFl_W_Meas': front_left, 'WhlFr_W_Meas': front_right,
                            'WhlRl_W_Meas': rear_left, 'WhlRr_W_Meas': rear_right})]


def _km_per_h_to_radps(speed_kmh: float) -> float:
    return speed_kmh / 3.6 / TIRE_RADIUS_M


def toyota() -> Car:
    """The Toyota of :mod:`tests.can.cars`."""
    return Car(name='toyota', dbc_name='toyota_nodsu_pt_generated.dbc',
               dbc_text=opendbc.get_generated_dbcs()['toyota_nodsu_pt_generated'],
               map_text=TOYOTA_MAP, torque_resolution_nm=0.03125,
               speed_resolution_radps=_km_per_h_to_radps(0.01), encode=_toyota_frames)


def ford() -> Car:
    """The Ford (Lincoln base powertrain) of :mod:`tests.can.cars`."""
    dbc_path = Path(opendbc.DBC_PATH) / 'ford_lincoln_base_pt.dbc'
    return Car(name='ford', dbc_name='ford_lincoln_base_pt.dbc',
               dbc_text=dbc_path.read_text(encoding='utf-8'), map_text=FORD_MAP,
               torque_resolution_nm=1.0, speed_resolution_radps=0.01, encode=_ford_frames)


def santa_fe() -> Car:
    """The Hyundai Santa Fe of :mod:`tests.can.cars`."""
    dbc_path = Path(opendbc.DBC_PATH) / 'hyundai_santafe_2007.dbc'
    return Car(name='santa_fe', dbc_name='hyundai_santafe_2007.dbc',
               dbc_text=dbc_path.read_text(encoding='utf-8'), map_text=SANTA_FE_MAP,
               torque_resolution_nm=0.390625 / 100.0 * SANTA_FE_REFERENCE_TORQUE_NM,
               speed_resolution_radps=_km_per_h_to_radps(0.125), encode=_santa_fe_frames)


CARS: dict[str, Callable[[], Car]] = {'toyota': toyota, 'santa_fe': santa_fe,
                                      'ford': ford}


def drive_frames(car: Car, drive: list[DriveMessage]) -> Iterator[can.Message]:
    """The CAN frames of ``drive`` encoded through ``car``'s DBC, timestamped at the stamps."""
    database = car.database()
    for message in drive:
        for frame_name, values in car.encode(message):
            frame = database.get_message_by_name(frame_name)
            # Every signal the map does not read is sent as raw 0 (its DBC offset).
            values = {signal.name: signal.offset for signal in frame.signals} | values
            # Not strict: the spinning wheel reaches 251 km/h, past the Toyota DBC's stated
            # maximum of 250 although the 16-bit raw value holds it (the import test checks
            # that it comes back).
            data = frame.encode(values, strict=False)
            yield can.Message(timestamp=message.stamp_ns / 1e9, arbitration_id=frame.frame_id,
                              is_extended_id=frame.is_extended_frame, data=data, channel=0)


def write_log(path: Path, frames: Iterator[can.Message] | list[can.Message]) -> Path:
    """Write ``frames`` with python-can's writer for ``path``'s suffix (``can.Logger``)."""
    with can.Logger(path) as logger:
        for frame in frames:
            logger.on_message_received(frame)
    return path



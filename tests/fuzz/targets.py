"""The fuzz targets: mutated bags through the reader and the replay, CDR through the decoders.

- ``bag``: an MCAP file (ours, mcap's with zstd or lz4 chunks, unchunked, without summary) with
  bytes flipped, set, inserted, deleted, duplicated or cut off, in chunks, in the summary or
  anywhere, goes through :class:`~tract_estimator.bag.mcap_bag.BagReader` (every message read
  and decoded) and :func:`~tract_estimator.replay.replay_offline`. It must replay, or raise a
  one-line :class:`~tract_estimator.bag.errors.BagError`.
- ``node-input``: the inputs' CDR bytes, mutated, through the node's raw-subscription
  conversion (``ros/conversions.py`` ``RAW_INPUTS``): a sample or a one-line InputDecodeError.
- ``cdr``: the CDR bytes of our messages, mutated, through
  :func:`~tract_estimator.messages.cdr.decode` (None or values, never an exception),
  ``mcap_ros2``'s decoder as the reader uses it and the conversion to a runtime sample: values,
  or a one-line BagError.
- ``repair``: mutated bags through :func:`~tract_estimator.bag.repair.repair_bag`, whose output
  must then read back whole: a repaired file, or a one-line BagError.
- ``params``: the parameter files of the repository mutated by ``tools/fuzz_parameter_files.py``
  (its mutations and its reading, as every ``tract`` command reads a file), read or refused
  with a ParameterFileError of one-line problems.

A new target (say, parameter files) is a :func:`~tests.fuzz.harness.register` call here.
"""

from __future__ import annotations

import random
import struct
from dataclasses import dataclass
from pathlib import Path

from mcap.writer import CompressionType, IndexType, Writer

from tests.fuzz.harness import Mutation, Target, register
from tract_estimator.bag.errors import BagError
from tract_estimator.bag.mcap_bag import (
    BagChannel,
    BagMessage,
    BagReader,
    BagWriter,
    MessageDecoder,
    OfferedQos,
)
from tract_estimator.bag.mcap_format import MAGIC, RECORD_HEAD, Opcode
from tract_estimator.bag.repair import repair_bag
from tract_estimator.config.params_file import load_params
from tract_estimator.messages.cdr import (
    decode,
    encode,
    encode_engine_torque,
    encode_gear_state,
    encode_wheel_quad,
)
from tract_estimator.messages.definitions import message_definition
from tract_estimator.messages.layouts import LAYOUTS
from tract_estimator.messages.outputs import OUTPUTS
from tract_estimator.messages.topics import (
    INPUT_TOPICS,
    TORQUE_CAP_TYPE,
    TRACTION_STATE_TYPE,
    TRUTH_TOPICS,
)
from tract_estimator.replay import replay_offline
from tract_estimator.replay.conversions import to_input
from tract_estimator.ros.conversions import RAW_INPUTS, InputDecodeError
from tract_estimator.runtime import GearSample, InputName, TorqueSample, WheelSpeedSample

REPO = Path(__file__).resolve().parents[2]
PARAMS = load_params(REPO / 'config' / 'default.yaml')
_INTERESTING = (0, 1, 2, 7, 8, 9, 0x7F, 0x80, 0xFF, 0x7FFF, 0xFFFF, 0x7FFFFFFF, 0xFFFFFFFF,
                2**63 - 1, 2**64 - 1)
"""Values that tend to break length and count fields."""


def _one_line(error: Exception) -> None:
    """A refusal must be one line; more is a finding."""
    if '\n' in str(error):
        raise AssertionError(f'a multi-line {type(error).__name__}: {error!r}') from error


# --- bags -----------------------------------------------------------------------------------

def _traction_state(stamp_ns: int, frame_id: str) -> bytes:
    """A TractionState: force, limit, margin, speed, acceleration, friction, 4 slips, status."""
    return encode(LAYOUTS[TRACTION_STATE_TYPE], stamp_ns, frame_id,
                  (1.0, 2.0, 0.5, 3.0, 0.1, 0.9, 0.1, 0.1, 0.1, 0.1, 1))


def _steps(count: int) -> list[tuple[str, int, bytes]]:
    """Inputs at 100 Hz and, every 4th step, truth: (relative topic, log time, CDR)."""
    messages = []
    for index in range(count):
        stamp = 1_000_000_000_000 + index * 10_000_000
        messages += [('engine_torque', stamp, encode_engine_torque(stamp, 'b', 120.0)),
                     ('gear', stamp + 1, encode_gear_state(stamp, 'b', 1 + index // 40)),
                     ('wheel_speeds', stamp + 2,
                      encode_wheel_quad(stamp, 'b', (10.0 + index,) * 4))]
        if index % 4 == 0:
            messages += [('truth/wheel_loads', stamp + 2,
                          encode_wheel_quad(stamp, 'b', (4000.0,) * 4)),
                         ('truth/traction_state', stamp + 2, _traction_state(stamp, 'b'))]
    return messages


TOPICS = {**INPUT_TOPICS, **TRUTH_TOPICS}


def _our_bag(path: Path, steps: int) -> bytes:
    with BagWriter(path, chunk_size=2048) as writer:
        ids = {relative: writer.add_topic(f'/{relative}', type_name, qos=OfferedQos.SENSOR_DATA)
               for relative, type_name in TOPICS.items()}
        for relative, log_time, data in _steps(steps):
            writer.write(ids[relative], log_time, data)
    return path.read_bytes()


def _mcap_bag(path: Path, steps: int, compression: CompressionType, *,
              chunked: bool = True, crcs: bool = True) -> bytes:
    with path.open('wb') as stream:
        writer = Writer(stream, chunk_size=2048, compression=compression,
                        index_types=IndexType.ALL, use_chunking=chunked, enable_crcs=crcs)
        writer.start(profile='ros2', library='fuzz seed')
        ids = {}
        for relative, type_name in TOPICS.items():
            definition = message_definition(type_name)
            schema = writer.register_schema(definition.type_name, 'ros2msg',
                                            definition.text.encode())
            ids[relative] = writer.register_channel(f'/{relative}', 'cdr', schema)
        for relative, log_time, data in _steps(steps):
            writer.add_message(ids[relative], log_time, data, log_time)
        writer.finish()
    return path.read_bytes()


def bag_seeds(scratch: Path) -> list[bytes]:
    """Small bags of seven kinds (about 40 steps each, several chunks).

    Two have no CRCs, so that damage inside their chunks reaches the record parser and the
    message decoders instead of stopping at the CRC check.
    """
    ours = _our_bag(scratch / 'seed.mcap', 40)
    data_end = ours.rindex(bytes([Opcode.DATA_END]) + struct.pack('<Q', 4))
    return [ours, ours[:data_end],  # ours, and ours without summary (a killed writer)
            _mcap_bag(scratch / 'seed.mcap', 40, CompressionType.ZSTD),
            _mcap_bag(scratch / 'seed.mcap', 40, CompressionType.LZ4),
            _mcap_bag(scratch / 'seed.mcap', 25, CompressionType.NONE, chunked=False),
            _mcap_bag(scratch / 'seed.mcap', 40, CompressionType.NONE, crcs=False),
            _mcap_bag(scratch / 'seed.mcap', 40, CompressionType.ZSTD, crcs=False)]


def _records(data: bytes) -> list[tuple[int, int, int]]:
    """Top-level records of an MCAP file: (offset, opcode, whole length), as far as they parse."""
    found, position = [], len(MAGIC)
    while position + RECORD_HEAD.size <= len(data):
        opcode, length = RECORD_HEAD.unpack_from(data, position)
        end = position + RECORD_HEAD.size + length
        if end > len(data):
            break
        found.append((position, opcode, end - position))
        position = end
    return found


@dataclass(frozen=True, slots=True)
class Edit:
    """One mutation of a bag.

    Attributes:
        kind: 0 flip a bit, 1 an interesting integer over a field, 2 cut off, 3 insert,
            4 delete a range, 5 duplicate a range, 6 random bytes over a range.
        region: 0 a chunk, 1 the summary section, 2 any top-level record, 3 the whole file.
        where: Position in the region, as a fraction of its length.
        size: Bytes concerned (range length; field size for kind 1, as 1, 2, 4 or 8).
        payload: Bytes inserted or written; for kind 0 its first byte picks the bit, for kind 1
            the value.
    """

    kind: int
    region: int
    where: float
    size: int
    payload: bytes


def _region(data: bytes, region: int, pick: float) -> tuple[int, int]:
    """The byte range of ``region`` (the ``pick``-th chunk or record): start, end."""
    records = _records(data)
    if region == 0:
        chunks = [(offset, length) for offset, opcode, length in records
                  if opcode == Opcode.CHUNK]
        if chunks:
            offset, length = chunks[min(int(pick * len(chunks)), len(chunks) - 1)]
            return offset, offset + length
    if region <= 1:
        summary = next((offset for offset, opcode, _ in records if opcode == Opcode.DATA_END),
                       None)
        if summary is not None:
            return summary, len(data)
    if region <= 2 and records:
        offset, _, length = records[min(int(pick * len(records)), len(records) - 1)]
        return offset, offset + length
    return 0, len(data)


def apply_edits(data: bytes, edits: list[Edit]) -> bytes:
    """``data`` with ``edits`` applied one after the other."""
    result = bytearray(data)
    for edit in edits:
        if not result:
            result.extend(edit.payload or b'\x00')
            continue
        start, end = _region(bytes(result), edit.region, edit.where)
        end = max(start + 1, min(end, len(result)))
        position = min(start + int(edit.where * (end - start)), end - 1)
        size = max(1, edit.size)
        if edit.kind == 0:
            result[position] ^= 1 << ((edit.payload[:1] or b'\x00')[0] % 8)
        elif edit.kind == 1:
            width = (1, 2, 4, 8)[size % 4]
            value = _INTERESTING[int.from_bytes(edit.payload[:1] or b'\x00', 'little')
                                 % len(_INTERESTING)] % (1 << (8 * width))
            result[position:position + width] = value.to_bytes(width, 'little')
        elif edit.kind == 2:
            del result[position:]
        elif edit.kind == 3:
            result[position:position] = edit.payload or b'\x00'
        elif edit.kind == 4:
            del result[position:position + size]
        elif edit.kind == 5:
            result[position:position] = result[position:position + size]
        else:
            result[position:position + len(edit.payload)] = edit.payload
    return bytes(result)


def random_edits(rng: random.Random) -> list[Edit]:
    """One to three edits drawn at random (regions weighted to chunks and the summary)."""
    return [Edit(kind=rng.randrange(7), region=rng.choices((0, 1, 2, 3), (4, 3, 2, 1))[0],
                 where=rng.random(), size=rng.choice((1, 2, 4, 8, 16, 64, 256, 512)),
                 payload=rng.randbytes(rng.randint(1, 64)))
            for _ in range(rng.randint(1, 3))]


def mutate_bytes(data: bytes, rng: random.Random) -> bytes:
    """:func:`random_edits` applied to ``data``."""
    return apply_edits(data, random_edits(rng))


def run_bag(data: bytes, scratch: Path) -> None:
    """Read and decode every message, then replay: values or one-line BagErrors only.

    A replay that runs must have written an output that reads back whole.
    """
    path = scratch / 'case.mcap'
    path.write_bytes(data)
    try:
        with BagReader(path) as reader:
            for message in reader.messages():
                try:
                    reader.decode(message)
                except BagError as error:
                    _one_line(error)
        out = scratch / 'replayed.mcap'
        summary = replay_offline(path, PARAMS, out)
    except BagError as error:
        _one_line(error)
        raise
    with BagReader(out) as written:
        count = sum(1 for _ in written.messages())
    if count != summary.copied_messages + len(OUTPUTS) * summary.outputs:
        raise AssertionError(f'the replay wrote {count} messages, not '
                             f'{summary.copied_messages} copied + {len(OUTPUTS)} x '
                             f'{summary.outputs}')


register(Target(name='bag', description='mutated MCAP bags through the reader and the replay',
                seeds=bag_seeds, run=run_bag, expected=(BagError,), mutate=mutate_bytes))


def run_repair(data: bytes, scratch: Path) -> None:
    """Repair, then read the repaired file back whole."""
    path = scratch / 'case.mcap'
    path.write_bytes(data)
    try:
        summary = repair_bag(path, scratch / 'repaired.mcap')
    except BagError as error:
        _one_line(error)
        raise
    with BagReader(summary.output) as reader:
        count = sum(1 for _ in reader.messages())
    if count != summary.messages or reader.message_count != summary.messages:
        raise AssertionError(f'repaired {summary.messages} messages, read {count} back')


register(Target(name='repair', description='mutated MCAP bags through tract repair',
                seeds=bag_seeds, run=run_repair, expected=(BagError,), mutate=mutate_bytes))


# --- CDR ------------------------------------------------------------------------------------

_TYPES = ('tract_estimator_msgs/msg/EngineTorque', 'tract_estimator_msgs/msg/GearState',
          'tract_estimator_msgs/msg/WheelSpeeds', TRACTION_STATE_TYPE, TORQUE_CAP_TYPE)
"""The message types of the CDR target; an input's first byte picks one."""
_TOPICS = {type_name: relative for relative, type_name in {**INPUT_TOPICS, **TRUTH_TOPICS,
                                                           'torque_cap': TORQUE_CAP_TYPE}.items()}


def cdr_seeds(scratch: Path) -> list[bytes]:
    """One message of each type, with frame ids of several lengths; the first byte names it."""
    stamp = 1_700_000_000_123_456_789
    seeds = []
    for frame_id in ('', 'b', 'base_link', 'x' * 13):
        for index, data in enumerate((
                encode_engine_torque(stamp, frame_id, 250.0),
                encode_gear_state(stamp, frame_id, -1),
                encode_wheel_quad(stamp, frame_id, (1.0, 2.0, 3.0, 4.0)),
                _traction_state(stamp, frame_id),
                encode(LAYOUTS[TORQUE_CAP_TYPE], stamp, frame_id, (99.0, True)))):
            seeds.append(bytes([index]) + data)
    return seeds


def mutate_cdr(data: bytes, rng: random.Random) -> bytes:
    """Mutate the CDR part (the first byte, which names the type, is kept)."""
    body = bytearray(data[1:])
    for _ in range(rng.randint(1, 3)):
        position = rng.randrange(len(body)) if body else 0
        kind = rng.randrange(5)
        if kind == 0 and body:
            body[position] ^= 1 << rng.randrange(8)
        elif kind == 1 and body:
            size = rng.choice((1, 2, 4, 8))
            value = rng.choice(_INTERESTING) % (1 << (8 * size))
            body[position:position + size] = value.to_bytes(size, 'little')
        elif kind == 2:
            del body[position:]
        elif kind == 3:
            body[position:position] = rng.randbytes(rng.randint(1, 16))
        else:
            del body[position:position + rng.randint(1, 16)]
    return data[:1] + bytes(body)


_DECODER = MessageDecoder('fuzz.mcap')


def run_cdr(data: bytes, scratch: Path) -> None:
    """The fixed-layout decode (never raises), the general decoder and the input conversion."""
    type_name = _TYPES[data[0] % len(_TYPES)] if data else _TYPES[0]
    cdr = data[1:]
    decode(LAYOUTS[type_name], cdr)
    relative = _TOPICS[type_name]
    definition = message_definition(type_name)
    channel = BagChannel(topic=f'/{relative}', type_name=definition.type_name,
                         message_encoding='cdr', schema_encoding='ros2msg',
                         schema_data=definition.text.encode())
    try:
        decoded = _DECODER.decode(BagMessage(channel=channel, log_time_ns=5, publish_time_ns=5,
                                             data=cdr))
        if relative in {name.value for name in InputName}:
            to_input(InputName(relative), decoded, 5, topic=channel.topic)
    except BagError as error:
        _one_line(error)
        raise


register(Target(name='cdr', description='mutated CDR messages through the decoders',
                seeds=cdr_seeds, run=run_cdr, expected=(BagError,), mutate=mutate_cdr))

# --- the node's raw inputs -----------------------------------------------------------------

_NODE_INPUTS = (InputName.ENGINE_TORQUE, InputName.GEAR, InputName.WHEEL_SPEEDS)
"""The inputs of the node-input target; an input's first byte picks one (as for ``cdr``)."""

_SAMPLE_TYPES = {InputName.ENGINE_TORQUE: TorqueSample, InputName.GEAR: GearSample,
                 InputName.WHEEL_SPEEDS: WheelSpeedSample}


def node_input_seeds(scratch: Path) -> list[bytes]:
    """The three input types' seeds of the ``cdr`` target."""
    return [seed for seed in cdr_seeds(scratch) if seed[0] < len(_NODE_INPUTS)]


def run_node_input(data: bytes, scratch: Path) -> None:
    """Bytes as the node's raw subscription hands them over, through the node's conversion.

    Our fixed layout, then rclpy's ``deserialize_message`` for anything it declines: a sample
    with a frame id, or an InputDecodeError of one line (the node logs it and counts it).
    """
    name = _NODE_INPUTS[data[0] % len(_NODE_INPUTS)] if data else _NODE_INPUTS[0]
    try:
        sample, frame_id = RAW_INPUTS[name].to_sample(data[1:], 5)
    except InputDecodeError as error:
        _one_line(error)
        raise
    # Any stamp may come (a negative one is before 1970: the estimator judges it, not this).
    assert isinstance(frame_id, str) and type(sample) is _SAMPLE_TYPES[name], (sample, frame_id)


register(Target(name='node-input', description="mutated input CDR through the node's decoding",
                seeds=node_input_seeds, run=run_node_input, expected=(InputDecodeError,),
                mutate=mutate_cdr))

# --- parameter files ------------------------------------------------------------------------

class ParameterFileRefusedError(Exception):
    """A mutated parameter file refused cleanly (``read_all`` said so): a refusal, counted."""


def _parameter_files() -> list[bytes]:
    return [path.read_bytes() for pattern in ('config/*.yaml', 'bags/*.yaml',
                                              'bags/independent/*.yaml',
                                              'examples/prototype/*.yaml')
            for path in sorted(REPO.glob(pattern))]


def params_seeds(scratch: Path) -> list[bytes]:
    """The repository's parameter files."""
    return _parameter_files()


_PARAMETER_FILES: list[bytes] = []


def mutate_params(data: bytes, rng: random.Random) -> bytes:
    """``tools/fuzz_parameter_files.py``'s mutation (it splices files, so it draws its own)."""
    from tools.fuzz_parameter_files import mutate

    if not _PARAMETER_FILES:
        _PARAMETER_FILES.extend(_parameter_files())
    return mutate(rng, _PARAMETER_FILES)


def run_params(data: bytes, scratch: Path) -> None:
    """Read the file as the commands do; a clean refusal is raised as ParameterFileRefusedError."""
    from tools.fuzz_parameter_files import read_all

    if read_all(data) == 'refused':
        raise ParameterFileRefusedError


register(Target(name='params', description='mutated parameter files through the reader',
                seeds=params_seeds, run=run_params, expected=(ParameterFileRefusedError,),
                mutate=mutate_params))

__all__ = ['Edit', 'Mutation', 'apply_edits', 'mutate_bytes']

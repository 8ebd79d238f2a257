"""Where an offline replay's time goes: each stage of it on its own, per 100 Hz tick.

``python -m bench.replay_stages [BAG PARAMS]`` (default ``bags/rwd_wet_open.mcap`` with its
parameter file) times, best of 7 in CPU time, each part of what ``replay_offline`` does, on
the build this process runs (``TRACT_ESTIMATOR_PURE_PYTHON=1`` for the Python source):

- read: every message of the bag through ``BagReader.record_batches``, each one's channel id
  and log time read where its record lies (what the replay loop reads of every message);
- decode: the inputs' CDR into runtime samples, read in place (``input_from_codec`` with the
  record's data span, the codec of each channel at hand as in the replay; the truth not
  counted);
- estimate: the samples through a fresh ``Estimator`` (``feed``);
- encode: every output set into its four CDR messages (``OutputEncoder.encode``);
- write: the bag's messages copied as they are (``BagWriter.copy_record``) and each output
  set after its wheel-speed message (``BagWriter.write_messages``), as the replay writes them;
- summary: the running summary of the inputs, outputs and truth loads;
- replay: the whole ``replay_offline``, for the sum to be compared with.

The stages' loops run in this (interpreted) script, so each call's entry costs a few tens of
ns more than from the compiled replay loop.
"""

from __future__ import annotations

import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from tract_estimator.bag.mcap_bag import BagReader, BagWriter, OfferedQos
from tract_estimator.bag.mcap_format import (
    message_channel_id,
    message_data_span,
    message_log_time,
)
from tract_estimator.compiled import build_status
from tract_estimator.config.estimator_settings import load_settings
from tract_estimator.config.params_file import load_params
from tract_estimator.messages.cdr import LayoutCodec, codec
from tract_estimator.messages.outputs import OUTPUTS, OutputEncoder
from tract_estimator.replay import ReplaySettings, replay_offline
from tract_estimator.replay.conversions import InputMessage, fixed_layout, input_from_codec
from tract_estimator.replay.offline import feed
from tract_estimator.replay.summary import SummaryAccumulator
from tract_estimator.runtime import Estimator, EstimatorOutput, InputName

ROOT = Path(__file__).resolve().parent.parent
BAG = ROOT / 'bags' / 'rwd_wet_open.mcap'
PARAMS = ROOT / 'bags' / 'gillespie_rwd_wet.yaml'


def _best_s(call: Callable[[], object], repeat: int = 7) -> float:
    best = float('inf')
    for _ in range(repeat):
        start = time.process_time()
        call()
        best = min(best, time.process_time() - start)
    return best


def stages(bag: Path, params_path: Path, out_dir: Path) -> dict[str, float]:
    """Each stage's best CPU time per wheel-speed message [us], and the whole replay's."""
    params, settings = load_params(params_path), load_settings(params_path)
    with BagReader(bag) as reader:
        channels = reader.channels
        # Every message as (channel, its records, its position), in the replay's order.
        raw = [(batch.channel(message_channel_id(batch.records, position)), batch.records,
                position)
               for batch in reader.record_batches() for position in batch.positions]
    layouts = {channel.key: fixed_layout(channel) for channel in channels}
    names = {str(name) for name in InputName}
    encoded_inputs: list[tuple[InputName, LayoutCodec, bytes, int, int, int]] = []
    for channel, records, position in raw:
        name = channel.topic.rsplit('/', 1)[-1]
        layout = layouts[channel.key]
        if name in names and layout is not None:
            start, end = message_data_span(records, position)
            encoded_inputs.append((InputName(name), codec(layout), records,
                                   message_log_time(records, position), start, end))
    inputs = [decoded for decoded in (
        input_from_codec(name, layout_codec, records, log_time, start=start, end=end)
        for name, layout_codec, records, log_time, start, end in encoded_inputs)
        if decoded is not None]
    outputs: list[tuple[InputMessage, EstimatorOutput]] = []

    def read() -> None:
        with BagReader(bag) as reader:
            for batch in reader.record_batches():
                records = batch.records
                for position in batch.positions:
                    message_channel_id(records, position)
                    message_log_time(records, position)

    def decode() -> None:
        for name, layout_codec, records, log_time_ns, start, end in encoded_inputs:
            input_from_codec(name, layout_codec, records, log_time_ns, start=start, end=end)

    def estimate() -> None:
        outputs.clear()
        estimator = Estimator(params, settings)
        for message in inputs:
            output = feed(estimator, message)
            if output is not None:
                outputs.append((message, output))

    estimate()
    encoder = OutputEncoder(OUTPUTS)
    # The output sets by the log time of their wheel-speed message, written after it.
    encoded = {message.log_time_ns: encoder.encode(output.record, message.frame_id)
               for message, output in outputs}

    def encode() -> None:
        for message, output in outputs:
            encoder.encode(output.record, message.frame_id)

    def write() -> None:
        with BagWriter(out_dir / 'stages.mcap') as writer:
            ids = {channel.key: writer.add_channel(channel) for channel in channels}
            output_ids = tuple(writer.add_topic(f'/stages/{output.topic}', output.type_name,
                                                qos=OfferedQos.RELIABLE) for output in OUTPUTS)
            for channel, records, position in raw:
                writer.copy_record(ids[channel.key], records, position)
                messages = encoded.get(message_log_time(records, position))
                if messages is not None and channel.topic.endswith('/wheel_speeds'):
                    writer.write_messages(output_ids, message_log_time(records, position),
                                          messages)

    def summarise() -> None:
        summary = SummaryAccumulator.for_params(params, compare_truth=True)
        for message in inputs:
            summary.add_input(message)
        for message, output in outputs:
            summary.add_output(output.record)
            summary.add_truth_loads(message.sample.stamp_ns, output.record.wheel_loads_n)
        summary.summary(bag='', output='', namespace='', interrupted=False)

    def replay() -> None:
        replay_offline(bag, params, out_dir / 'replay.mcap',
                       settings=ReplaySettings(estimator=settings))

    ticks = len(outputs)
    return {name: _best_s(call) / ticks * 1e6 for name, call in (
        ('read', read), ('decode', decode), ('estimate', estimate), ('encode', encode),
        ('write', write), ('summary', summarise), ('replay', replay))}


def main(argv: Sequence[str]) -> int:
    """Print the stages of ``argv`` (BAG PARAMS) or of the default bag."""
    bag, params_path = (Path(argv[0]), Path(argv[1])) if argv else (BAG, PARAMS)
    with tempfile.TemporaryDirectory() as out_dir:
        result = stages(bag, params_path, Path(out_dir))
    parts = sum(value for name, value in result.items() if name != 'replay')
    print(f'{bag.name} on {build_status()}, us per wheel-speed message (CPU time):')
    print('  ' + '  '.join(f'{name} {value:.1f}' for name, value in result.items())
          + f'  (stages together {parts:.1f})')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))

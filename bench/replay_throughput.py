"""Offline replay throughput against decoding the same bag with ``mcap_ros2``, and memory.

Throughput: input-bag messages per second of :func:`tract_estimator.replay.replay_offline`
(read, decode, estimate, write every input and output), against only iterating and decoding
the bag with ``mcap.reader.make_reader(..., decoder_factories=[mcap_ros2 DecoderFactory()])``
and ``iter_decoded_messages()``; best of a few runs of each. The real-time factor is the bag's
duration over the replay's wall time.

Memory: peak resident set of a fresh process replaying a one-hour synthetic 100 Hz bag, against
one replaying a one-minute bag (each child reports its own ``VmHWM``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from bench.table import Row, checked
from tract_estimator.compiled import PURE_PYTHON_ENV, build_status
from tract_estimator.config.params_file import load_params
from tract_estimator.replay import replay_offline

SPEEDUP_TARGET = 2.0
"""Target: replay at least this many times the decode-only message rate."""
REAL_TIME_TARGET = 1000.0
"""Target: a 100 Hz bag replays at least this many times faster than real time."""
MEMORY_TARGET = 1.10
"""Target: peak RSS of the long bag within this factor of the short one's."""


@dataclass(frozen=True, slots=True)
class Throughput:
    """One bag's replay against its decode-only baseline.

    Attributes:
        label: Which bag, for the table.
        messages: Messages in the bag.
        duration_s: Span of the bag's log times [s].
        replay_s: Best wall time of ``replay_offline`` [s].
        summary_s: Best wall time of ``replay_offline`` without an output bag (``out_path``
            None: what ``tract fleet`` runs per bag without ``--out-dir``) [s].
        decode_s: Best wall time of iterating and decoding with ``mcap_ros2`` [s].
        pure_replay_s: Best wall time of the replay on the Python source, in a child process
            (``TRACT_ESTIMATOR_PURE_PYTHON=1``; NaN when not measured) [s].
        build: What this process's replay ran on (``tract_estimator.compiled``).
    """

    label: str
    messages: int
    duration_s: float
    replay_s: float
    summary_s: float
    decode_s: float
    pure_replay_s: float
    build: str


def decode_only(bag: Path) -> int:
    """Iterate and decode every message of ``bag`` with ``mcap_ros2``; the message count."""
    count = 0
    with bag.open('rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _ in reader.iter_decoded_messages():
            count += 1
    return count


def measure(label: str, bag: Path, params_path: Path, out: Path, *,
            repeat: int = 3) -> Throughput:
    """Best-of-``repeat`` replay and decode-only times of ``bag``, and the pure-Python replay's."""
    params = load_params(params_path)
    replay_s = summary_s = decode_s = float('inf')
    messages, duration_s = 0, 0.0
    for _ in range(repeat):
        # Each timed replay writes a new file, as a first `tract replay` does: replacing the
        # previous repeat's file would add the file system's release of its blocks (~1.4 ms on
        # this machine's ext4, mounted with discard) to the replay's time.
        out.unlink(missing_ok=True)
        start = time.perf_counter()
        summary = replay_offline(bag, params, out)
        replay_s = min(replay_s, time.perf_counter() - start)
        start = time.perf_counter()
        bare = replay_offline(bag, params, None)
        summary_s = min(summary_s, time.perf_counter() - start)
        if bare.as_dict() != summary.as_dict() | {'output': ''}:
            raise RuntimeError(f'{bag}: the replay without an output bag summed up otherwise')
        start = time.perf_counter()
        messages = decode_only(bag)
        decode_s = min(decode_s, time.perf_counter() - start)
        duration_s = summary.duration_s
        if summary.copied_messages != messages:
            raise RuntimeError(f'{bag}: replay copied {summary.copied_messages} of '
                               f'{messages} messages')
    out.unlink(missing_ok=True)
    pure = replay_in_child(bag, params_path, out, pure_python=True, repeat=repeat)
    return Throughput(label=label, messages=messages, duration_s=duration_s,
                      replay_s=replay_s, summary_s=summary_s, decode_s=decode_s,
                      pure_replay_s=pure.wall_s, build=build_status())


def throughput_rows(result: Throughput) -> list[Row]:
    """Replay rate against decode-only rate, and the real-time factor."""
    replay_rate = result.messages / result.replay_s
    decode_rate = result.messages / result.decode_s
    real_time = result.duration_s / result.replay_s
    return [
        checked(f'replay: {result.label} [msg/s]', f'{replay_rate:,.0f}',
                f'{decode_rate:,.0f} (mcap_ros2 decode only)', replay_rate / decode_rate,
                target=f'>= {SPEEDUP_TARGET:g}x', test=lambda ratio: ratio >= SPEEDUP_TARGET),
        checked(f'replay: {result.label}, real-time factor', f'{real_time:,.0f}x',
                f'{result.duration_s:.1f} s of bag in {result.replay_s:.3f} s', real_time,
                target=f'>= {REAL_TIME_TARGET:g}x',
                test=lambda ratio: ratio >= REAL_TIME_TARGET),
        checked(f'replay: {result.label}, no output bag (fleet), real-time factor',
                f'{result.duration_s / result.summary_s:,.0f}x',
                f'{result.duration_s:.1f} s of bag in {result.summary_s:.3f} s',
                result.duration_s / result.summary_s, target=f'>= {REAL_TIME_TARGET:g}x',
                test=lambda ratio: ratio >= REAL_TIME_TARGET),
        Row(f'replay: {result.label}, Python source [s]', f'{result.pure_replay_s:.3f}',
            f'{result.replay_s:.3f} ({result.build})', result.pure_replay_s / result.replay_s),
    ]


@dataclass(frozen=True, slots=True)
class PeakMemory:
    """Peak RSS of one replay in a fresh process.

    Attributes:
        bag: The bag replayed.
        messages: Messages in it.
        peak_rss_mib: The child's peak resident set [MiB].
        wall_s: The child's replay time [s] (without interpreter start-up).
    """

    bag: Path
    messages: int
    peak_rss_mib: float
    wall_s: float


def replay_in_child(bag: Path, params_path: Path, out: Path, *, pure_python: bool = False,
                    repeat: int = 1) -> PeakMemory:
    """Replay ``bag`` in a fresh interpreter; the peak RSS it reports of itself.

    Not ``wait4``'s ``ru_maxrss``: on Linux that also counts the parent's pages at the fork.
    ``pure_python`` runs the Python source instead of the compiled build; the wall time is the
    best of ``repeat`` replays.
    """
    env = {**os.environ, PURE_PYTHON_ENV: '1'} if pure_python else None
    process = subprocess.Popen(
        [sys.executable, '-m', 'bench.replay_child', str(bag), str(params_path), str(out),
         str(repeat)],
        stdout=subprocess.PIPE, text=True, cwd=Path(__file__).resolve().parent.parent, env=env)
    assert process.stdout is not None
    report = process.stdout.read()
    process.wait()
    out.unlink(missing_ok=True)
    if process.returncode != 0:
        raise RuntimeError(f'replay of {bag} failed with exit code {process.returncode}')
    result = json.loads(report)
    return PeakMemory(bag=bag, messages=int(result['messages']),
                      peak_rss_mib=int(result['peak_rss_kib']) / 1024.0,
                      wall_s=float(result['wall_s']))


def memory_rows(long: PeakMemory, short: PeakMemory, *, long_label: str,
                short_label: str) -> list[Row]:
    """Peak RSS of the long bag against the short one's."""
    ratio = long.peak_rss_mib / short.peak_rss_mib
    return [checked(f'memory: peak RSS, {long_label} ({long.messages:,} msg) [MiB]',
                    f'{long.peak_rss_mib:.1f}',
                    f'{short.peak_rss_mib:.1f} ({short_label}, {short.messages:,} msg)', ratio,
                    target=f'<= {MEMORY_TARGET:.2f}x',
                    test=lambda value: value <= MEMORY_TARGET)]

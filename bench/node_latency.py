"""Node latency, CPU and drops across two processes over loopback, against a bare rclpy relay.

Node and relay (:mod:`bench.relay`) run the same way: their own process started with the same
Python, SingleThreadedExecutor, the node's QoS, raw inputs, and per wheel-speed message one
message on every output topic with the node's sizes in bytes. Each is pinned to one core with
``taskset -c`` and the bench process to another, where the machine has two (this keeps the
sender off the target's core; on a shared machine other processes still come and go).

The bench process publishes ``engine_torque`` and ``gear`` at 100 Hz throughout (so that the
node is OK, not STALE) and ``wheel_speeds`` at the rate under test from a paced thread, all as
raw CDR, and receives ``torque_cap`` raw on a SingleThreadedExecutor in another thread (only
the cap: a subscriber per output would cost the bench process more than the node; the target
still publishes all of them, with no reader for the other three). Latency is the receive time
minus the send time of the wheel-speed message with the same header stamp, so it includes both
processes' executors and Fast DDS over loopback. CPU is the target's utime + stime
(``/proc/<pid>/stat``, all its threads) over the window. A drop is a wheel-speed message sent
whose cap never came back.

A repeat starts the relay and the node, each in its own process and ROS domain (with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, under a namespace of the run, :data:`NAMESPACE`),
both pinned to the same core and both kept running through the repeat, and measures them in
turns: each rate's messages are sent in :data:`SLICES` slices per target, relay and node
alternating (with the lean relay at 1 kHz: every order of the three in turn), so that whatever
the shared machine does meanwhile (other processes, a neighbour's load, frequency changes)
falls on all alike instead of on whichever ran during it. Each target's slices are pooled into
one window per rate (its percentiles, drops and CPU over the slices' time). Ratios are node
over relay within one repeat; the table gives their median over the repeats and their range.

The relay is a bare rclpy node, with rclpy's default QoS-event handlers on its endpoints; the
node has none (``docs/node.md``), which is most of what it saves. At 1 kHz a third target
takes its turn in the slices, the lean relay (``bench.relay --lean``: the relay without them,
as the node; it has no report timer): the rows against it show what the node's own work
costs (no target).
"""

from __future__ import annotations

import functools
import itertools
import os
import shutil
import signal
import statistics
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from bench.table import Row

P99_TARGET = 1.10
"""Target: the node's p99 latency at most this factor of the relay's (both rates)."""
CPU_TARGET = 1.20
"""Target: the node's CPU use at 1 kHz at most this factor of the relay's."""
DOMAINS = {'relay': 88, 'node': 89, 'lean': 87}
"""ROS domain of each target (and of the bench process while it measures it)."""
FRAME_ID = 'base_link'
NAMESPACE = f'/bench_{os.getpid()}'
"""Namespace of the target's topics: other processes on this machine that happen to use the
same ROS domain (test suites use 1..101) neither feed the target nor answer the probe."""
SLICES = 500
"""Turns per rate and target in a repeat (each sends count / SLICES wheel speeds: 10 of the
5000, 10 ms at 1 kHz). The machine's disturbances (stalls of several milliseconds, in clusters
of tens to hundreds of milliseconds) last longer than a turn, so each falls on every target
alike: with 50 turns of 100 the 1 kHz p99 ratio of one run spread 0.63-9.9x over its three
repeats, with 500 of 10 0.94-1.05x (``BENCHMARKS.md``)."""
_CLOCK_TICKS_PER_S = os.sysconf('SC_CLK_TCK')
_STARTUP_TIMEOUT_S = 30.0
_STAMP = struct.Struct('<iI')


@dataclass(frozen=True, slots=True)
class Window:
    """One measurement window at one wheel-speed rate.

    Attributes:
        rate_hz: Wheel-speed rate [Hz].
        sent: Wheel-speed messages sent.
        latencies_us: Latency of each received torque_cap [us].
        cpu_pct: The target's CPU use over the window [% of one core].
    """

    rate_hz: float
    sent: int
    latencies_us: tuple[float, ...]
    cpu_pct: float

    @property
    def received(self) -> int:
        """torque_cap messages matched to a sent wheel-speed message."""
        return len(self.latencies_us)

    @property
    def drops(self) -> int:
        """Wheel-speed messages sent whose torque_cap did not come back."""
        return self.sent - self.received

    def percentile(self, fraction: float) -> float:
        """A latency percentile [us] (nearest rank); NaN without samples."""
        if not self.latencies_us:
            return float('nan')
        ordered = sorted(self.latencies_us)
        return ordered[min(len(ordered) - 1, max(0, round(fraction * len(ordered)) - 1))]


@dataclass(frozen=True, slots=True)
class TargetResult:
    """Both windows of one target (``relay`` or ``node``)."""

    name: str
    slow: Window
    fast: Window


@dataclass(frozen=True, slots=True)
class Repeat:
    """One repeat: the relay and the node in alternating slices; the lean relay at 1 kHz."""

    relay: TargetResult
    node: TargetResult
    lean: Window | None = None


@dataclass(frozen=True, slots=True)
class Pinning:
    """Which cores the target and the bench process run on (None: not pinned)."""

    target: frozenset[int] | None
    bench: frozenset[int] | None

    def describe(self) -> str:
        """One line for the log."""
        if self.target is None:
            return 'not pinned (fewer than two cores available)'
        return (f'target on core {",".join(map(str, sorted(self.target)))} (taskset -c), '
                f'bench process on core {",".join(map(str, sorted(self.bench or ())))}')


def pinning() -> Pinning:
    """The target on the first available core, the bench process on the others."""
    if not hasattr(os, 'sched_getaffinity'):
        return Pinning(None, None)
    cores = sorted(os.sched_getaffinity(0))
    if len(cores) < 2:
        return Pinning(None, None)
    return Pinning(frozenset(cores[:1]), frozenset(cores[1:]))


@contextmanager
def _bench_process_on(cores: frozenset[int] | None) -> Iterator[None]:
    if cores is None:
        yield
        return
    before = os.sched_getaffinity(0)
    os.sched_setaffinity(0, cores)
    try:
        yield
    finally:
        os.sched_setaffinity(0, before)


def _cpu_ticks(pid: int) -> int:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return int(fields[11]) + int(fields[12])  # utime, stime (fields 14 and 15)


def _command(name: str, params_path: Path, cores: frozenset[int] | None) -> list[str]:
    if name == 'lean':
        command = [sys.executable, '-m', 'bench.relay', '--lean', '--ros-args']
    elif name == 'relay' and BASELINE_TREE is None:
        command = [sys.executable, '-m', 'bench.relay', '--ros-args']
    else:
        command = [sys.executable, '-m', 'tract_estimator.ros.node', '--executor', 'single',
                   '--ros-args', '--params-file', str(params_path)]
    command += ['-r', f'__ns:={NAMESPACE}']
    taskset = shutil.which('taskset')
    if cores is not None and taskset is not None:
        command = [taskset, '-c', ','.join(map(str, sorted(cores))), *command]
    return command


BASELINE_TREE: Path | None = None
"""When set (``python -m bench.node_latency --against TREE``), the baseline is the node of
that source tree (another checkout: ``git archive main | tar -x -C DIR``, built there) instead
of the relay: a before/after comparison of the node, measured the same way."""


def _tree(name: str) -> Path:
    """The source tree a target runs from (its working directory: first on its path)."""
    if name == 'relay' and BASELINE_TREE is not None:
        return BASELINE_TREE
    return Path(__file__).resolve().parent.parent


def _stamp_ns(data: bytes) -> int:
    sec, nanosec = _STAMP.unpack_from(data, 4)
    return int(sec) * 1_000_000_000 + int(nanosec)


@dataclass
class _Probe:
    """The bench side: raw publishers, the raw torque_cap subscription and the send times."""

    domain_id: int
    sent_ns: dict[int, int] = field(default_factory=dict)
    latencies_ns: list[int] = field(default_factory=list)
    ok_states: int = 0

    def __post_init__(self) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        from tract_estimator_msgs.msg import (
            EngineTorque,
            GearState,
            TorqueCap,
            TractionState,
            WheelSpeeds,
        )

        from tract_estimator.messages.cdr import decode, encode
        from tract_estimator.messages.layouts import LAYOUTS
        from tract_estimator.messages.topics import INPUT_TOPICS, TRACTION_STATE_TYPE
        from tract_estimator.ros.qos import INPUT_QOS, OUTPUT_QOS

        self.context = Context()
        rclpy.init(context=self.context, domain_id=self.domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        # A name per domain: both probes of a repeat live in this process (one rosout each).
        self.node = rclpy.create_node(f'bench_probe_{self.domain_id}', namespace=NAMESPACE,
                                      context=self.context)
        types = {'engine_torque': EngineTorque, 'gear': GearState, 'wheel_speeds': WheelSpeeds}
        self.publishers = {topic: self.node.create_publisher(message_type, topic, INPUT_QOS)
                           for topic, message_type in types.items()}
        # The module's encode and decode only, which every version of the package has: the
        # same bench measures the node before raw CDR.
        self.encode, self.layouts = encode, {topic: LAYOUTS[INPUT_TOPICS[topic]]
                                             for topic in types}
        state = LAYOUTS[TRACTION_STATE_TYPE]
        self.decode_state = functools.partial(decode, state)
        self.state_size = len(encode(state, 0, FRAME_ID, (0,) * sum(
            field.count for field in state.fields)))
        self.speeds_pub = self.publishers['wheel_speeds']
        reliable_deep = OUTPUT_QOS.__class__(history=OUTPUT_QOS.history, depth=1000,
                                             reliability=OUTPUT_QOS.reliability,
                                             durability=OUTPUT_QOS.durability)
        self.cap_sub = self.node.create_subscription(TorqueCap, 'torque_cap', self._on_cap,
                                                     reliable_deep, raw=True)
        self.state_sub = self.node.create_subscription(TractionState, 'traction_state',
                                                       self._on_state, reliable_deep, raw=True)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._spinner = threading.Thread(target=self._spin, daemon=True)
        self._spinner.start()

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        try:
            while self.context.ok():
                self.executor.spin_once(timeout_sec=0.05)
        except (ExternalShutdownException, RuntimeError):
            pass

    def _on_cap(self, data: bytes) -> None:
        now = time.perf_counter_ns()
        sent = self.sent_ns.pop(_stamp_ns(data), None)  # each stamp counts once
        if sent is not None:
            self.latencies_ns.append(now - sent)

    def _on_state(self, data: bytes) -> None:
        # Without the padding to 4 that DDS adds (a strict decoder would decline it).
        decoded = self.decode_state(data[:self.state_size])
        if decoded is not None and decoded[1][-1] == 0:  # status, the last field: OK
            self.ok_states += 1

    def matched(self) -> bool:
        """The target's subscription and publisher are discovered."""
        return (self.speeds_pub.get_subscription_count() > 0
                and self.cap_sub.get_publisher_count() > 0)

    def run(self, rate_hz: float, count: int) -> tuple[int, list[int]]:
        """Publish ``count`` wheel speeds at ``rate_hz``; sent count and latencies [ns]."""
        encode, layouts = self.encode, self.layouts
        torque_layout, gear_layout = layouts['engine_torque'], layouts['gear']
        speeds_layout = layouts['wheel_speeds']
        torque_pub = self.publishers['engine_torque'].publish
        gear_pub = self.publishers['gear'].publish
        speeds_pub = self.speeds_pub.publish
        self.sent_ns.clear()
        self.latencies_ns = []
        period_ns = round(1e9 / rate_hz)
        side_every = max(1, round(rate_hz / 100.0))
        start = time.perf_counter_ns()
        last_stamp = 0
        for index in range(count):
            deadline = start + index * period_ns
            delay = deadline - time.perf_counter_ns()
            if delay > 0:
                time.sleep(delay * 1e-9)
            stamp = max(time.time_ns(), last_stamp + 1)
            last_stamp = stamp
            if index % side_every == 0:
                torque_pub(encode(torque_layout, stamp, FRAME_ID, (120.0,)))
                gear_pub(encode(gear_layout, stamp, FRAME_ID, (2,)))
            data = encode(speeds_layout, stamp, FRAME_ID, (40.0, 40.1, 41.5, 41.8))
            self.sent_ns[stamp] = time.perf_counter_ns()
            speeds_pub(data)
        last_call = time.monotonic() + 0.5  # stragglers: until every cap is back, or 0.5 s
        while self.sent_ns and time.monotonic() < last_call:
            time.sleep(0.001)
        return count, list(self.latencies_ns)

    def close(self) -> None:
        """Stop spinning and shut the context down."""
        self.context.try_shutdown()
        self._spinner.join(timeout=5.0)
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.destroy()


def _stop(process: subprocess.Popen[bytes]) -> None:
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


@dataclass
class _Running:
    """A target's process and the probe talking to it."""

    name: str
    process: subprocess.Popen[bytes]
    probe: _Probe


@contextmanager
def _running(name: str, params_path: Path, pinned: Pinning) -> Iterator[_Running]:
    """Start ``name`` (relay or node) in its own process; wait until it answers, then yield."""
    env = {**os.environ, 'ROS_DOMAIN_ID': str(DOMAINS[name]),
           'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    process = subprocess.Popen(_command(name, params_path, pinned.target), env=env,
                               cwd=_tree(name),
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    probe: _Probe | None = None
    try:
        probe = _Probe(DOMAINS[name])
        deadline = time.monotonic() + _STARTUP_TIMEOUT_S
        while not probe.matched():
            if process.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f'{name}: did not start (exit code {process.poll()})')
            time.sleep(0.05)
        # Warm-up until outputs flow and the state says OK (the relay's zeros are OK).
        while True:
            probe.run(100.0, 20)
            if probe.latencies_ns and probe.ok_states > 0:
                break
            if process.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f'{name}: no outputs (OK status) within the start-up time')
        probe.node.destroy_subscription(probe.state_sub)
        yield _Running(name, process, probe)
    finally:
        if probe is not None:
            probe.close()
        _stop(process)


@dataclass
class _Pooled:
    """One target's slices at one rate, added up."""

    sent: int = 0
    latencies_ns: list[int] = field(default_factory=list)
    cpu_ticks: int = 0
    elapsed_s: float = 0.0

    def add_slice(self, target: _Running, rate_hz: float, count: int) -> None:
        before, started = _cpu_ticks(target.process.pid), time.monotonic()
        sent, latencies = target.probe.run(rate_hz, count)
        self.cpu_ticks += _cpu_ticks(target.process.pid) - before
        self.elapsed_s += time.monotonic() - started
        self.sent += sent
        self.latencies_ns += latencies

    def window(self, rate_hz: float) -> Window:
        cpu_pct = (100.0 * self.cpu_ticks / _CLOCK_TICKS_PER_S / self.elapsed_s
                   if self.elapsed_s > 0 else float('nan'))
        return Window(rate_hz=rate_hz, sent=self.sent,
                      latencies_us=tuple(value / 1e3 for value in self.latencies_ns),
                      cpu_pct=cpu_pct)


def measure_repeat(params_path: Path, *, slow_count: int, fast_count: int, pinned: Pinning,
                   node_first: bool = False, slices: int = SLICES, slow_hz: float = 100.0,
                   fast_hz: float = 1000.0) -> Repeat:
    """The targets running, measured in alternating slices at each rate (see the module)."""
    with _running('relay', params_path, pinned) as relay, \
            _running('node', params_path, pinned) as node, \
            _running('lean', params_path, pinned) as lean:
        pair = (node, relay) if node_first else (relay, node)
        windows: dict[str, list[Window]] = {'relay': [], 'node': [], 'lean': []}
        for rate_hz, count, targets in ((slow_hz, slow_count, pair),
                                        (fast_hz, fast_count, (*pair, lean))):
            pooled = {target.name: _Pooled() for target in targets}
            sizes = [count // slices + (1 if index < count % slices else 0)
                     for index in range(slices)]
            # Every order of the targets in turn (two: alternating), so that each follows
            # each other as often (they share a core).
            orders = list(itertools.permutations(targets))
            for index, size in enumerate(sizes):
                for target in orders[index % len(orders)]:
                    pooled[target.name].add_slice(target, rate_hz, size)
            for name, pool in pooled.items():
                windows[name].append(pool.window(rate_hz))
    return Repeat(relay=TargetResult('relay', *windows['relay']),
                  node=TargetResult('node', *windows['node']), lean=windows['lean'][0])


def measure(params_path: Path, *, slow_count: int = 5000, fast_count: int = 5000,
            repeats: int = 3, log: Callable[[str], None] | None = None) -> list[Repeat]:
    """``repeats`` repeats of the relay and the node, pinned where the machine allows."""
    pinned = pinning()
    if log is not None:
        log(f'  pinning: {pinned.describe()}; {SLICES} alternating slices per rate and target')
    results = []
    with _bench_process_on(pinned.bench):
        for index in range(repeats):
            repeat = measure_repeat(params_path, slow_count=slow_count, fast_count=fast_count,
                                    pinned=pinned, node_first=index % 2 == 1,
                                    slices=min(SLICES, slow_count, fast_count))
            results.append(repeat)
            if log is not None:
                for line in summary_lines([repeat]):
                    log(f'  repeat {index + 1}: {line}')
    return results


def _ratio(measured: float, baseline: float) -> float:
    return measured / baseline if baseline > 0 else float('nan')


def _spread(ratios: Sequence[float]) -> str:
    return f'{min(ratios):.3g}-{max(ratios):.3g}x' if len(ratios) > 1 else ''


def _paired_row(name: str, repeats: Sequence[Repeat], value: Callable[[TargetResult], float],
                unit_format: str, target: float | None = None) -> Row:
    """Median node and relay figures, median and range of the per-repeat ratios."""
    node = [value(repeat.node) for repeat in repeats]
    relay = [value(repeat.relay) for repeat in repeats]
    return _ratio_row(name, node, relay, 'relay', unit_format, target)


def _ratio_row(name: str, node: Sequence[float], baseline_values: Sequence[float],
               baseline_name: str, unit_format: str, target: float | None = None) -> Row:
    ratios = [_ratio(a, b) for a, b in zip(node, baseline_values, strict=True)]
    ratio = statistics.median(ratios)
    measured = format(statistics.median(node), unit_format)
    baseline = f'{format(statistics.median(baseline_values), unit_format)} ({baseline_name})'
    if target is None:
        return Row(name, measured, baseline, ratio, spread=_spread(ratios))
    return Row(name, measured, baseline, ratio, f'<= {target:.2f}x', ratio <= target,
               _spread(ratios))


def _slow(target: TargetResult) -> Window:
    return target.slow


def _fast(target: TargetResult) -> Window:
    return target.fast


def _percentile_of(window: Callable[[TargetResult], Window],
                   fraction: float) -> Callable[[TargetResult], float]:
    def percentile(target: TargetResult) -> float:
        return window(target).percentile(fraction)
    return percentile


def _cpu_of(window: Callable[[TargetResult], Window]) -> Callable[[TargetResult], float]:
    def cpu(target: TargetResult) -> float:
        return window(target).cpu_pct
    return cpu


def rows(repeats: Sequence[Repeat]) -> list[Row]:
    """Latency, CPU and drop rows of the node against the relay, over the repeats."""
    result: list[Row] = []
    windows = (('100 Hz', _slow), ('1 kHz', _fast))
    for rate, window in windows:
        for label, fraction in (('p50', 0.50), ('p99', 0.99), ('max', 1.0)):
            result.append(_paired_row(f'node: latency {rate} {label} [us]', repeats,
                                      _percentile_of(window, fraction), ',.0f',
                                      P99_TARGET if label == 'p99' else None))
    result.append(_paired_row('node: CPU at 100 Hz [% of one core]', repeats, _cpu_of(_slow),
                              '.1f'))
    result.append(_paired_row('node: CPU at 1 kHz [% of one core]', repeats, _cpu_of(_fast),
                              '.1f', CPU_TARGET))
    for rate, window in windows:
        sent = window(repeats[0].node).sent
        node_drops = [window(repeat.node).drops for repeat in repeats]
        relay_drops = [window(repeat.relay).drops for repeat in repeats]
        result.append(Row(f'node: drops at {rate} [of {sent}, each repeat]',
                          ', '.join(map(str, node_drops)),
                          f'{", ".join(map(str, relay_drops))} (relay)', float('nan'),
                          'none dropped', max(node_drops) == 0))
    leans = [repeat.lean for repeat in repeats if repeat.lean is not None]
    if len(leans) == len(repeats):
        node_fast = [repeat.node.fast for repeat in repeats]
        for label, fraction in (('p50', 0.50), ('p99', 0.99)):
            result.append(_ratio_row(
                f'node: latency 1 kHz {label}, against the lean relay '
                '[us]', [window.percentile(fraction) for window in node_fast],
                [window.percentile(fraction) for window in leans], 'lean relay', ',.0f'))
        result.append(_ratio_row(
            'node: CPU at 1 kHz, against the lean relay [% of one core]',
            [window.cpu_pct for window in node_fast], [window.cpu_pct for window in leans],
            'lean relay', '.1f'))
    return result


def summary_lines(repeats: Sequence[Repeat]) -> list[str]:
    """One line per repeat, target and window, for the log."""
    return [f'{result.name}: {window.rate_hz:g} Hz sent {window.sent}, received '
            f'{window.received}, p50 {window.percentile(0.5):.0f} us, p99 '
            f'{window.percentile(0.99):.0f} us, CPU {window.cpu_pct:.1f} %'
            for repeat in repeats for result in (repeat.relay, repeat.node)
            for window in (result.slow, result.fast)] + [
        f'lean relay: {window.rate_hz:g} Hz sent {window.sent}, received {window.received}, '
        f'p50 {window.percentile(0.5):.0f} us, p99 {window.percentile(0.99):.0f} us, CPU '
        f'{window.cpu_pct:.1f} %' for repeat in repeats
        for window in ([repeat.lean] if repeat.lean is not None else [])]


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m bench.node_latency``: the node against the relay, or another tree's node."""
    import argparse

    global BASELINE_TREE
    parser = argparse.ArgumentParser(prog='python -m bench.node_latency', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--against', type=Path, metavar='TREE',
                        help='baseline: the node of this source tree instead of the relay '
                             '(its rows still say relay)')
    parser.add_argument('--count', type=int, default=5000,
                        help='wheel speeds per rate, target and repeat')
    parser.add_argument('--repeats', type=int, default=3)
    options = parser.parse_args(argv)
    if options.against is not None:
        BASELINE_TREE = options.against.resolve()
    from bench.table import format_table

    root = Path(__file__).resolve().parent.parent
    repeats = measure(root / 'config' / 'gillespie_rwd.yaml', slow_count=options.count,
                      fast_count=options.count, repeats=options.repeats,
                      log=lambda line: print(line, flush=True))
    print(format_table(rows(repeats)))
    return 0


if __name__ == '__main__':
    sys.exit(main())

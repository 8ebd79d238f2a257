"""Node latency and CPU across two processes over loopback, against a bare rclpy relay.

The bench process publishes ``engine_torque`` and ``gear`` at 100 Hz throughout (so the node is
OK, not STALE) and ``wheel_speeds`` at the rate under test from a paced thread, and receives
``torque_cap`` on a SingleThreadedExecutor. Latency is the receive time in the bench process
minus the send time of the wheel-speed message with the same header stamp (both sides copy it),
so it includes both processes' DDS and executor costs. The target process's CPU use over the
100 Hz window comes from ``/proc/<pid>/stat`` (utime + stime). Each target runs in a ROS domain of
its own, with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``.
"""

from __future__ import annotations

import os
import signal
import statistics
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from bench.table import Row, checked

if TYPE_CHECKING:
    from std_msgs.msg import Header
    from tract_estimator_msgs.msg import TorqueCap, TractionState

P99_TARGET = 1.10
"""Target: the node's p99 latency at 1 kHz at most this factor of the relay's."""
DOMAINS = {'relay': 88, 'node': 89}
"""ROS domain of each target (and of the bench process while it measures it)."""
FRAME_ID = 'base_link'
_CLOCK_TICKS_PER_S = os.sysconf('SC_CLK_TCK')
_STARTUP_TIMEOUT_S = 30.0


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


def _cpu_ticks(pid: int) -> int:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return int(fields[11]) + int(fields[12])  # utime, stime (fields 14 and 15)


def _command(name: str, params_path: Path) -> list[str]:
    if name == 'relay':
        return [sys.executable, '-m', 'bench.relay']
    return [sys.executable, '-m', 'tract_estimator.ros.node', '--executor', 'single',
            '--ros-args', '--params-file', str(params_path)]


@dataclass
class _Probe:
    """The bench side: publishers, the torque_cap subscription and the send times."""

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

        from tract_estimator.ros.qos import INPUT_QOS, OUTPUT_QOS

        self._types = (EngineTorque, GearState, WheelSpeeds)
        self.context = Context()
        rclpy.init(context=self.context, domain_id=self.domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('bench_probe', context=self.context)
        self.torque_pub = self.node.create_publisher(EngineTorque, 'engine_torque', INPUT_QOS)
        self.gear_pub = self.node.create_publisher(GearState, 'gear', INPUT_QOS)
        self.speeds_pub = self.node.create_publisher(WheelSpeeds, 'wheel_speeds', INPUT_QOS)
        reliable_deep = OUTPUT_QOS.__class__(history=OUTPUT_QOS.history, depth=1000,
                                             reliability=OUTPUT_QOS.reliability,
                                             durability=OUTPUT_QOS.durability)
        self.cap_sub = self.node.create_subscription(TorqueCap, 'torque_cap', self._on_cap,
                                                     reliable_deep)
        self.state_sub = self.node.create_subscription(TractionState, 'traction_state',
                                                       self._on_state, reliable_deep)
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

    def _on_cap(self, msg: TorqueCap) -> None:
        now = time.perf_counter_ns()
        stamp = msg.header.stamp
        sent = self.sent_ns.get(stamp.sec * 1_000_000_000 + stamp.nanosec)
        if sent is not None:
            self.latencies_ns.append(now - sent)

    def _on_state(self, msg: TractionState) -> None:
        if msg.status == 0:
            self.ok_states += 1

    def header(self, stamp_ns: int) -> Header:
        from builtin_interfaces.msg import Time
        from std_msgs.msg import Header

        return Header(stamp=Time(sec=stamp_ns // 1_000_000_000,
                                 nanosec=stamp_ns % 1_000_000_000), frame_id=FRAME_ID)

    def matched(self) -> bool:
        """The target's subscription and publisher are discovered."""
        return (self.speeds_pub.get_subscription_count() > 0
                and self.cap_sub.get_publisher_count() > 0)

    def run(self, rate_hz: float, duration_s: float) -> tuple[int, list[int]]:
        """Publish wheel speeds at ``rate_hz`` for ``duration_s``; sent count and latencies."""
        engine_torque, gear_state, wheel_speeds = self._types
        self.sent_ns.clear()
        self.latencies_ns = []
        period_ns = round(1e9 / rate_hz)
        side_every = max(1, round(rate_hz / 100.0))
        count = round(rate_hz * duration_s)
        start = time.perf_counter_ns()
        last_stamp = 0
        for index in range(count):
            deadline = start + index * period_ns
            delay = deadline - time.perf_counter_ns()
            if delay > 0:
                time.sleep(delay * 1e-9)
            stamp = max(time.time_ns(), last_stamp + 1)
            last_stamp = stamp
            header = self.header(stamp)
            if index % side_every == 0:
                self.torque_pub.publish(engine_torque(header=header, torque_nm=120.0))
                self.gear_pub.publish(gear_state(header=header, gear=2))
            message = wheel_speeds(header=header, front_left=40.0, front_right=40.1,
                                   rear_left=41.5, rear_right=41.8)
            self.sent_ns[stamp] = time.perf_counter_ns()
            self.speeds_pub.publish(message)
        time.sleep(0.5)  # stragglers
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


def measure_target(name: str, params_path: Path, *, slow_s: float, fast_s: float,
                   slow_hz: float = 100.0, fast_hz: float = 1000.0) -> TargetResult:
    """Start ``name`` (relay or node) in its own process and measure both windows."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    domain = DOMAINS[name]
    env = {**os.environ, 'ROS_DOMAIN_ID': str(domain),
           'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    root = Path(__file__).resolve().parent.parent
    process = subprocess.Popen(_command(name, params_path), env=env, cwd=root,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    probe = _Probe(domain)
    try:
        deadline = time.monotonic() + _STARTUP_TIMEOUT_S
        while not probe.matched():
            if process.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f'{name}: did not start (exit code {process.poll()})')
            time.sleep(0.05)
        # Warm-up until outputs flow (and, for the node, its status is OK).
        while True:
            probe.run(100.0, 0.2)
            if probe.latencies_ns and (name == 'relay' or probe.ok_states > 0):
                break
            if process.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f'{name}: no outputs (OK status) within the start-up time')
        probe.node.destroy_subscription(probe.state_sub)
        windows = []
        for rate_hz, duration_s in ((slow_hz, slow_s), (fast_hz, fast_s)):
            before, started = _cpu_ticks(process.pid), time.monotonic()
            sent, latencies = probe.run(rate_hz, duration_s)
            cpu_s = (_cpu_ticks(process.pid) - before) / _CLOCK_TICKS_PER_S
            cpu_pct = 100.0 * cpu_s / (time.monotonic() - started)
            windows.append(Window(rate_hz=rate_hz, sent=sent,
                                  latencies_us=tuple(value / 1e3 for value in latencies),
                                  cpu_pct=cpu_pct))
    finally:
        probe.close()
        _stop(process)
    return TargetResult(name=name, slow=windows[0], fast=windows[1])


def measure(params_path: Path, *, slow_s: float = 5.0,
            fast_s: float = 5.0) -> tuple[TargetResult, TargetResult]:
    """The relay's and the node's windows, one after the other."""
    relay = measure_target('relay', params_path, slow_s=slow_s, fast_s=fast_s)
    node = measure_target('node', params_path, slow_s=slow_s, fast_s=fast_s)
    return relay, node


def _latency_rows(rate: str, node: Window, relay: Window) -> list[Row]:
    result = []
    for label, fraction in (('p50', 0.50), ('p99', 0.99), ('max', 1.0)):
        measured, baseline = node.percentile(fraction), relay.percentile(fraction)
        name = f'node: latency {rate} {label} [us]'
        ratio = measured / baseline
        if rate == '1 kHz' and label == 'p99':
            result.append(checked(name, f'{measured:,.0f}', f'{baseline:,.0f} (relay)', ratio,
                                  target=f'<= {P99_TARGET:.2f}x',
                                  test=lambda value: value <= P99_TARGET))
        else:
            result.append(Row(name, f'{measured:,.0f}', f'{baseline:,.0f} (relay)', ratio))
    return result


def rows(relay: TargetResult, node: TargetResult) -> list[Row]:
    """Latency, CPU and drop rows of the node against the relay."""
    node_drops = node.fast.sent - node.fast.received
    relay_drops = relay.fast.sent - relay.fast.received
    return [
        *_latency_rows('100 Hz', node.slow, relay.slow),
        *_latency_rows('1 kHz', node.fast, relay.fast),
        Row('node: CPU at 100 Hz [% of one core]', f'{node.slow.cpu_pct:.1f}',
            f'{relay.slow.cpu_pct:.1f} (relay)', node.slow.cpu_pct / relay.slow.cpu_pct
            if relay.slow.cpu_pct > 0 else float('nan')),
        Row('node: CPU at 1 kHz [% of one core]', f'{node.fast.cpu_pct:.1f}',
            f'{relay.fast.cpu_pct:.1f} (relay)', node.fast.cpu_pct / relay.fast.cpu_pct
            if relay.fast.cpu_pct > 0 else float('nan')),
        Row(f'node: drops at 1 kHz [of {node.fast.sent}]', f'{node_drops}',
            f'{relay_drops} (relay)', float('nan'), 'none dropped', node_drops == 0),
    ]


def summary_lines(results: Sequence[TargetResult]) -> list[str]:
    """One line per target and window, for the log."""
    return [f'{result.name}: {window.rate_hz:g} Hz sent {window.sent}, received '
            f'{window.received}, median {statistics.median(window.latencies_us or [0.0]):.0f} '
            f'us, CPU {window.cpu_pct:.1f} %'
            for result in results for window in (result.slow, result.fast)]

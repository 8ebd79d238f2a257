"""Soak: the node process at 1 kHz for a long time with the inputs' faults injected at random.

``python -m bench.soak --duration-s 3600`` (``make soak``, ``make soak SOAK_S=120``) starts the
node as its own process (``player.process.NodeProcess``, ``use_sim_time``, in a ROS domain of its
own, ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) and drives it from this one: ``wheel_speeds`` at
1 kHz, ``engine_torque`` at 100 Hz, ``gear`` at 10 Hz and ``/clock`` at 100 Hz, on a sim time
that follows the wall clock. About every two seconds it injects one fault at random: a gap in
an input, a NaN, infinite or implausible value, an unknown gear, a sample stamped in the future
or the past, inputs left unstamped (the node stamps them on receipt), sim time jumping back 10 s
(a bag played with ``--loop``) or forward 5 s, and parameter updates inside and outside their
ranges through the SetParameters service.

It reports the node's resident memory (``/proc/<pid>/status``, sampled every 5 s; the growth is
a least-squares slope after a warm-up), the callback errors the node counts in ``/diagnostics``,
the outputs whose status is OK although a value is not finite (every published value is
checked), parameter updates whose outcome was not the expected one, and the rates. The
goals: flat memory, no callback error, no non-finite OK output, every update answered as
expected. Exit code 0 when all are met.
"""

from __future__ import annotations

import argparse
import math
import os
import random
import statistics
import sys
import threading
import time
from collections import Counter, OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tract_estimator.messages.cdr import (
    _message_struct,
    encode_engine_torque,
    encode_gear_state,
    encode_wheel_quad,
)
from tract_estimator.messages.layouts import LAYOUTS

ROOT = Path(__file__).resolve().parents[1]
PARAMS = ROOT / 'config' / 'gillespie_rwd.yaml'
DOMAIN_ID = 86
NAMESPACE = '/soak'
RSS_PERIOD_S = 5.0
FAULT_PERIOD_S = 2.0
FRAME_ID = 'base_link'
RADIUS_M = 0.3302
RSS_ALLOWANCE_MB = 1.0
RSS_ALLOWANCE_MB_PER_H = 1.0
"""Memory counts as flat when it grows by less than 1 MB plus 1 MB per hour after the warm-up
(the allocator moves by a few hundred kB either way; a leak of one object per message at 1 kHz
is megabytes within minutes)."""


@dataclass
class Tally:
    """What the soak saw; updated from the subscription callbacks and the driving loop."""

    sent: Counter[str] = field(default_factory=Counter)
    faults: Counter[str] = field(default_factory=Counter)
    outputs: Counter[str] = field(default_factory=Counter)
    ok_not_finite: int = 0
    not_finite_examples: list[str] = field(default_factory=list)
    status_counts: Counter[int] = field(default_factory=Counter)
    updates: Counter[str] = field(default_factory=Counter)
    unexpected_updates: list[str] = field(default_factory=list)
    callback_errors: int = 0
    diagnostics_received: int = 0
    diagnostic_messages: Counter[str] = field(default_factory=Counter)
    rss_kb: list[tuple[float, int]] = field(default_factory=list)
    statuses: OrderedDict[int, int] = field(default_factory=OrderedDict)
    caps: OrderedDict[int, float] = field(default_factory=OrderedDict)
    lock: threading.Lock = field(default_factory=threading.Lock)

    def remember(self, table: OrderedDict[int, Any], stamp_ns: int, value: Any) -> None:
        """Keep ``value`` for ``stamp_ns`` among the last 5000 stamps of ``table``."""
        table[stamp_ns] = value
        while len(table) > 5000:
            table.popitem(last=False)

    def not_finite(self, what: str, stamp_ns: int) -> None:
        """Count an OK output with a non-finite value, keeping the first few as examples."""
        self.ok_not_finite += 1
        if len(self.not_finite_examples) < 10:
            self.not_finite_examples.append(f'{what} at stamp {stamp_ns}')


def _rss_kb(pid: int) -> int:
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1])
    return 0


def _slope_mb_per_h(samples: list[tuple[float, int]]) -> float:
    """Least-squares slope of RSS over time [MB/h]; NaN with fewer than three samples."""
    if len(samples) < 3:
        return math.nan
    times = [t for t, _ in samples]
    values = [kb / 1024.0 for _, kb in samples]
    mean_t, mean_v = statistics.fmean(times), statistics.fmean(values)
    numerator = sum((t - mean_t) * (v - mean_v) for t, v in zip(times, values, strict=True))
    denominator = sum((t - mean_t) ** 2 for t in times)
    return numerator / denominator * 3600.0 if denominator else math.nan


GOOD_UPDATES: tuple[tuple[str, Callable[[random.Random], float]], ...] = (
    ('road.friction_coefficient', lambda rng: rng.uniform(0.2, 1.2)),
    ('estimator.engine_torque_timeout_s', lambda rng: rng.uniform(0.2, 1.0)),
    ('estimator.fallback_torque_cap_nm', lambda rng: rng.uniform(0.0, 50.0)),
    ('vehicle.mass_kg', lambda rng: rng.uniform(1200.0, 2500.0)),
    ('diagnostics.period_s', lambda rng: rng.uniform(0.5, 2.0)),
    ('estimator.max_future_s', lambda rng: rng.uniform(0.2, 1.0)),
)
BAD_UPDATES = (
    ('vehicle.tire_radius_m', 1e-200), ('vehicle.tire_radius_m', 1e300),
    ('drivetrain.final_drive_ratio', 1e300), ('vehicle.mass_kg', 5e-324),
    ('vehicle.mass_kg', 1e308), ('vehicle.wheelbase_m', 1e308), ('vehicle.mass_kg', math.nan),
    ('road.friction_coefficient', 3.0), ('estimator.gear_timeout_s', 0.0),
    ('vehicle.mass_kg', 1500), ('drivetrain.gear_ratios', [3.5, 1e-200, 1.36, 1.0, 0.78]),
    ('vehicle.cg_to_front_axle_m', 2.7), ('use_example_vehicle', True),
)


class Soak:
    """The driving side: publishers, raw output subscriptions, the fault schedule."""

    def __init__(self, context: Any, tally: Tally, rng: random.Random) -> None:
        """Create the publishers and subscriptions in ``context``."""
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rcl_interfaces.srv import SetParameters
        from rosgraph_msgs.msg import Clock
        from tract_estimator_msgs.msg import (
            EngineTorque,
            FrictionEstimate,
            GearState,
            TorqueCap,
            TractionState,
            WheelLoads,
            WheelSpeeds,
        )

        from tract_estimator.ros.qos import INPUT_QOS, OUTPUT_QOS

        self.tally, self.rng = tally, rng
        self.node = rclpy.create_node('soak_driver', namespace=NAMESPACE, context=context)
        self.clock_type = Clock
        self.clock_pub = self.node.create_publisher(Clock, '/clock', 10)
        self.torque_pub = self.node.create_publisher(EngineTorque, 'engine_torque', INPUT_QOS)
        self.gear_pub = self.node.create_publisher(GearState, 'gear', INPUT_QOS)
        self.speeds_pub = self.node.create_publisher(WheelSpeeds, 'wheel_speeds', INPUT_QOS)
        deep = type(OUTPUT_QOS)(history=OUTPUT_QOS.history, depth=2000,
                                reliability=OUTPUT_QOS.reliability,
                                durability=OUTPUT_QOS.durability)
        self.subscriptions = [
            self.node.create_subscription(TorqueCap, 'torque_cap', self._on_cap, deep,
                                          raw=True),
            self.node.create_subscription(TractionState, 'traction_state', self._on_state,
                                          deep, raw=True),
            self.node.create_subscription(WheelLoads, 'wheel_loads', self._on_loads, deep,
                                          raw=True),
            self.node.create_subscription(FrictionEstimate, 'friction_estimate',
                                          self._on_friction, deep, raw=True),
            self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                          10),
        ]
        self.set_client = self.node.create_client(SetParameters,
                                                  f'{NAMESPACE}/tract_estimator/set_parameters')
        self.set_type = SetParameters
        self.unpack = {topic: _message_struct(LAYOUTS[type_name], FRAME_ID)[0].unpack_from
                       for topic, type_name in (
                           ('torque_cap', 'tract_estimator_msgs/msg/TorqueCap'),
                           ('traction_state', 'tract_estimator_msgs/msg/TractionState'),
                           ('wheel_loads', 'tract_estimator_msgs/msg/WheelLoads'),
                           ('friction_estimate',
                            'tract_estimator_msgs/msg/FrictionEstimate'))}

    # Outputs, unpacked from the raw CDR with the layouts of messages/ (the node publishes the
    # frame id it was given, so the layout is fixed; Fast DDS may pad the end, which unpack_from
    # leaves alone).

    def _on_cap(self, data: bytes) -> None:
        _, sec, nanosec, _, _, cap, _active = self.unpack['torque_cap'](data)
        with self.tally.lock:
            self.tally.outputs['torque_cap'] += 1
            self.tally.remember(self.tally.caps, sec * 1_000_000_000 + nanosec, cap)

    def _on_state(self, data: bytes) -> None:
        _, sec, nanosec, _, _, *values, status = self.unpack['traction_state'](data)
        stamp_ns = sec * 1_000_000_000 + nanosec
        with self.tally.lock:
            tally = self.tally
            tally.outputs['traction_state'] += 1
            tally.status_counts[status] += 1
            tally.remember(tally.statuses, stamp_ns, status)
            if status == 0:
                if not all(math.isfinite(value) for value in values):
                    tally.not_finite('traction_state', stamp_ns)
                cap = tally.caps.get(stamp_ns)
                # Only gears 1..5 are driven here, so an OK cap is always finite.
                if cap is not None and not math.isfinite(cap):
                    tally.not_finite(f'torque_cap {cap!r}', stamp_ns)

    def _on_loads(self, data: bytes) -> None:
        _, sec, nanosec, _, _, *values = self.unpack['wheel_loads'](data)
        stamp_ns = sec * 1_000_000_000 + nanosec
        with self.tally.lock:
            self.tally.outputs['wheel_loads'] += 1
            if self.tally.statuses.get(stamp_ns) == 0 and not all(
                    math.isfinite(value) for value in values):
                self.tally.not_finite('wheel_loads', stamp_ns)

    def _on_friction(self, data: bytes) -> None:
        _, sec, nanosec, _, _, *values, _source = self.unpack['friction_estimate'](data)
        stamp_ns = sec * 1_000_000_000 + nanosec
        with self.tally.lock:
            self.tally.outputs['friction_estimate'] += 1
            if self.tally.statuses.get(stamp_ns) == 0 and not all(
                    math.isfinite(value) for value in values):
                self.tally.not_finite('friction_estimate', stamp_ns)

    def _on_diagnostics(self, array: Any) -> None:
        for status in array.status:
            values = {item.key: item.value for item in status.values}
            if 'callback errors' in values:
                with self.tally.lock:
                    self.tally.diagnostics_received += 1
                    self.tally.diagnostic_messages[status.message[:100]] += 1
                    self.tally.callback_errors = max(self.tally.callback_errors,
                                                     int(values['callback errors']))

    # Parameter updates.

    def update(self, good: bool) -> None:
        """Ask for one update, in range or not; the answer is checked when it comes."""
        from rclpy.parameter import Parameter

        if good:
            name, draw = self.rng.choice(GOOD_UPDATES)
            value: Any = draw(self.rng)
        else:
            name, value = self.rng.choice(BAD_UPDATES)
        request = self.set_type.Request(parameters=[Parameter(name, value=value)
                                                    .to_parameter_msg()])
        future = self.set_client.call_async(request)
        future.add_done_callback(lambda done: self._answered(done, name, value, good))
        with self.tally.lock:
            self.tally.updates['asked in range' if good else 'asked out of range'] += 1

    def _answered(self, future: Any, name: str, value: Any, good: bool) -> None:
        [result] = future.result().results
        with self.tally.lock:
            self.tally.updates['accepted' if result.successful else 'refused'] += 1
            if result.successful != good:
                self.tally.unexpected_updates.append(
                    f'{name} = {value!r}: {"accepted" if result.successful else "refused"} '
                    f'({result.reason})')


def drive(soak: Soak, duration_s: float, node_pid: int, rate_hz: float) -> float:
    """Publish at ``rate_hz`` for ``duration_s`` with faults; return the achieved rate [Hz]."""
    from builtin_interfaces.msg import Time

    rng, tally = soak.rng, soak.tally
    period_s = 1.0 / rate_hz
    sim_ns = 1_000_000_000_000  # sim time, moved with the steps (and by the jumps)
    gear, torque_nm, speed_mps = 2, 120.0, 10.0
    gaps: dict[str, float] = {}  # input -> wall time its gap ends
    unstamped_until = 0.0
    start = time.monotonic()
    next_rss = start
    next_fault = start + FAULT_PERIOD_S
    step = 0

    def time_msg(stamp_ns: int) -> Time:
        sec, nanosec = divmod(max(0, stamp_ns), 1_000_000_000)
        return Time(sec=sec, nanosec=nanosec)

    while (now := time.monotonic()) - start < duration_s:
        step += 1
        sim_ns += round(period_s * 1e9)
        stamp_ns = 0 if now < unstamped_until else sim_ns
        one_off: dict[str, Any] = {}
        if now >= next_fault:
            next_fault = now + rng.expovariate(1.0 / FAULT_PERIOD_S)
            fault = rng.choice(('torque_gap', 'gear_gap', 'speeds_gap', 'nan_torque',
                                'inf_torque', 'huge_torque', 'nan_speed', 'inf_speed',
                                'huge_speed', 'bad_gear', 'future_torque', 'future_gear',
                                'near_future_torque', 'past_torque', 'unstamped', 'clock_back',
                                'clock_forward', 'param_in_range', 'param_out_of_range'))
            tally.faults[fault] += 1
            if fault.endswith('_gap'):
                gaps[fault.removesuffix('_gap')] = now + rng.uniform(0.05, 2.0)
            elif fault == 'unstamped':
                unstamped_until = now + rng.uniform(0.2, 2.0)
            elif fault == 'clock_back':
                sim_ns -= 10_000_000_000
            elif fault == 'clock_forward':
                sim_ns += 5_000_000_000
            elif fault.startswith('param_'):
                soak.update(good=fault == 'param_in_range')
            else:
                one_off[fault] = True
        if step % 10 == 0:
            soak.clock_pub.publish(soak.clock_type(clock=time_msg(sim_ns)))
            tally.sent['clock'] += 1
        if step % 10 == 0 and now >= gaps.get('torque', 0.0):
            value = torque_nm + rng.uniform(-20.0, 20.0)
            torque_stamp = stamp_ns
            if one_off.get('nan_torque'):
                value = math.nan
            elif one_off.get('inf_torque'):
                value = -math.inf
            elif one_off.get('huge_torque'):
                value = 1e9
            if one_off.get('future_torque'):
                torque_stamp = sim_ns + 1_000_000 * 1_000_000_000
            elif one_off.get('near_future_torque'):
                torque_stamp = sim_ns + 300_000_000
            elif one_off.get('past_torque'):
                torque_stamp = sim_ns - 10_000_000_000
            soak.torque_pub.publish(encode_engine_torque(torque_stamp, FRAME_ID, value))
            tally.sent['engine_torque'] += 1
        if step % 100 == 0 and now >= gaps.get('gear', 0.0):
            if rng.random() < 0.1:
                gear = rng.randint(1, 5)
            sent_gear = 9 if one_off.get('bad_gear') else gear
            gear_stamp = sim_ns + 1_000_000 * 1_000_000_000 if one_off.get(
                'future_gear') else stamp_ns
            soak.gear_pub.publish(encode_gear_state(gear_stamp, FRAME_ID, sent_gear))
            tally.sent['gear'] += 1
        if now >= gaps.get('speeds', 0.0):
            speed_mps = min(40.0, max(1.0, speed_mps + rng.uniform(-0.05, 0.05)))
            wheel = speed_mps / RADIUS_M
            speeds = [wheel, wheel, wheel * 1.02, wheel * 1.02]
            if one_off.get('nan_speed'):
                speeds[rng.randrange(4)] = math.nan
            elif one_off.get('inf_speed'):
                speeds[rng.randrange(4)] = math.inf
            elif one_off.get('huge_speed'):
                speeds[rng.randrange(4)] = 1e7
            soak.speeds_pub.publish(encode_wheel_quad(stamp_ns, FRAME_ID, (
                speeds[0], speeds[1], speeds[2], speeds[3])))
            tally.sent['wheel_speeds'] += 1
        if now >= next_rss:
            next_rss = now + RSS_PERIOD_S
            with tally.lock:
                tally.rss_kb.append((now - start, _rss_kb(node_pid)))
        delay = start + step * period_s - time.monotonic()
        if delay > 0.0:
            time.sleep(delay)
    return tally.sent['wheel_speeds'] / (time.monotonic() - start)


def report(tally: Tally, duration_s: float, rate_hz: float, warmup_s: float,
           node_exit: int | None) -> tuple[list[str], bool]:
    """The report lines and whether every goal was met."""
    after = [(t, kb) for t, kb in tally.rss_kb if t >= warmup_s]
    slope = _slope_mb_per_h(after)
    first_mb = after[0][1] / 1024.0 if after else math.nan
    last_mb = after[-1][1] / 1024.0 if after else math.nan
    peak_mb = max(kb for _, kb in tally.rss_kb) / 1024.0 if tally.rss_kb else math.nan
    sent = tally.sent['wheel_speeds']
    growth_mb = last_mb - first_mb
    hours = (after[-1][0] - after[0][0]) / 3600.0 if after else 0.0
    allowed_mb = RSS_ALLOWANCE_MB + RSS_ALLOWANCE_MB_PER_H * hours
    flat = math.isfinite(growth_mb) and growth_mb < allowed_mb
    goals = (flat and tally.callback_errors == 0 and tally.ok_not_finite == 0
             and not tally.unexpected_updates and node_exit == 0
             and tally.diagnostics_received > 0)
    lines = [
        f'soak: {duration_s:.0f} s, wheel_speeds at {rate_hz:.0f} Hz achieved '
        f'({sent} sent; {tally.sent["engine_torque"]} engine_torque, {tally.sent["gear"]} '
        f'gear, {tally.sent["clock"]} /clock)',
        f'outputs: {tally.outputs["traction_state"]} traction_state '
        f'({100.0 * tally.outputs["traction_state"] / max(1, sent):.2f} % of wheel_speeds), '
        f'{tally.outputs["torque_cap"]} torque_cap, {tally.outputs["wheel_loads"]} '
        f'wheel_loads, {tally.outputs["friction_estimate"]} friction_estimate; status OK '
        f'{tally.status_counts[0]}, STALE {tally.status_counts[1]}, INVALID '
        f'{tally.status_counts[2]}',
        f'faults injected: {sum(tally.faults.values())} '
        f'({", ".join(f"{name} {count}" for name, count in sorted(tally.faults.items()))})',
        f'parameter updates: {tally.updates["asked in range"]} in range, '
        f'{tally.updates["asked out of range"]} out of range; {tally.updates["accepted"]} '
        f'accepted, {tally.updates["refused"]} refused; {len(tally.unexpected_updates)} '
        'not as expected',
        f'RSS: {first_mb:.1f} MB after the {warmup_s:.0f} s warm-up, {last_mb:.1f} MB at the end '
        f'({growth_mb:+.2f} MB; least-squares slope {slope:+.2f} MB/h over {len(after)} '
        f'samples), peak {peak_mb:.1f} MB: {"flat" if flat else "NOT flat"} (goal: under '
        f'{allowed_mb:.2f} MB)',
        f'callback errors (from /diagnostics, {tally.diagnostics_received} reports): '
        f'{tally.callback_errors}',
        f'OK outputs with a non-finite value: {tally.ok_not_finite}',
        f'node exit code after SIGINT: {node_exit}',
        f'goals {"met" if goals else "NOT met"}',
    ]
    lines += [f'  /diagnostics said {count}x: {message}'
              for message, count in tally.diagnostic_messages.most_common(3)]
    lines += [f'  not finite: {example}' for example in tally.not_finite_examples]
    lines += [f'  unexpected update: {example}' for example in tally.unexpected_updates[:10]]
    return lines, goals


def main(argv: list[str] | None = None) -> int:
    """Run the soak; print the report; exit 0 when every goal was met."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--duration-s', type=float, default=3600.0,
                        help='how long to drive the node [s] (default 3600)')
    parser.add_argument('--rate-hz', type=float, default=1000.0,
                        help='wheel_speeds rate [Hz] (default 1000)')
    parser.add_argument('--seed', type=int, default=1, help='random seed of the faults')
    parser.add_argument('--domain-id', type=int, default=DOMAIN_ID,
                        help=f'ROS domain of the node and the driver (default {DOMAIN_ID})')
    arguments = parser.parse_args(argv)

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from tract_estimator.player.process import NodeProcess

    env = {**os.environ, 'ROS_DOMAIN_ID': str(arguments.domain_id),
           'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'  # this process's DDS too
    tally = Tally()
    context = Context()
    rclpy.init(context=context, domain_id=arguments.domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    soak = Soak(context, tally, random.Random(arguments.seed))
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(soak.node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    # The default input depth (100): a node that cannot keep up drops wheel speeds (counted
    # in the report) rather than falling seconds behind them.
    process = NodeProcess(PARAMS, env=env,
                          ros_args=('-r', f'__ns:={NAMESPACE}', '-p', 'use_sim_time:=true'))
    node_exit: int | None = None
    try:
        process.start()
        process.wait_until(lambda: all(sub.get_publisher_count() > 0
                                       for sub in soak.subscriptions)
                           and soak.speeds_pub.get_subscription_count() > 0
                           and soak.set_client.service_is_ready(),
                           spin=time.sleep, what='connected')
        assert process.pid is not None
        print(f'soak: node pid {process.pid}, {arguments.duration_s:g} s at '
              f'{arguments.rate_hz:g} Hz, seed {arguments.seed}', flush=True)
        rate = drive(soak, arguments.duration_s, process.pid, arguments.rate_hz)
        time.sleep(2.0)  # the last outputs and a last diagnostics report
    finally:
        node_exit = process.stop()
        output = process.output_tail(2000)
        process.close()
        # The spin thread ends before the node and the context go: a thread still in rclpy's
        # wait at interpreter exit ended a run in "terminate called without an active
        # exception" (after its report, exit status 134), as tests/ros/harness.py explains.
        executor.shutdown(timeout_sec=2.0)
        spinner.join(timeout=5.0)
        soak.node.destroy_node()
        context.try_shutdown()
    warmup_s = min(120.0, 0.1 * arguments.duration_s)
    lines, goals = report(tally, arguments.duration_s, rate, warmup_s, node_exit)
    print('\n'.join(lines))
    if not goals:
        print(f'node output (tail):\n{output}')
    return 0 if goals else 1


if __name__ == '__main__':
    sys.exit(main())

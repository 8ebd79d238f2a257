"""Where the node's time goes per input: ``python -m bench.node_profile``.

The node (:class:`tract_estimator.ros.node.TractEstimatorNode`, built as ``main()`` builds it)
runs in this process on a SingleThreadedExecutor, pinned to one core; a sender child process,
pinned to the other core where there is one, publishes ``engine_torque`` and ``gear`` at
100 Hz and ``wheel_speeds`` at the rate under test as raw CDR, and subscribes all four outputs
(reliable, as a real consumer would, so that the node's writers do their acknowledgements).

Before the node is built, wrappers are put around what it calls per message:

* rclpy's ``Executor._take_subscription`` (rcl take; for a typed subscription also the
  deserialisation and the conversion to a Python message),
* each subscription's callback (everything the node does with a message),
* ``Estimator.on_wheel_speeds``, ``on_engine_torque`` and ``on_gear``,
* ``Publisher.publish`` (for a message: conversion to C and serialisation, then the write;
  for bytes: the write),
* the node's conversions in and out: the raw node's ``RawInput.to_sample`` and
  ``OutputEncoder.encode``, or the typed node's ``torque_sample``, ``gear_sample``,
  ``wheel_speed_sample`` and ``output_messages`` (whichever the node module has: the same
  script profiles the node before and after raw CDR).

The node's compiled path (``ros/raw_path.py``, the default build) calls the estimator and the
codecs from C, past the Python-level wrappers: its breakdown has one row for all of it, the
callbacks' own work (everything the callbacks do but publishing), which the relay's row
compares with; the finer rows appear for a node that calls them from Python (the source
build, ``TRACT_ESTIMATOR_PURE_PYTHON=1``, or the node before the compiled path).

Each stage's cost per call is the median of its wall-clock durations (robust to the
preemptions of a shared machine), less the cost of the timing wrappers nested inside it. The
executor's own share is the spin thread's CPU time per step (``time.thread_time_ns``) less
every stage inside it; "middleware threads" is the rest of the process's CPU (Fast DDS's
receive and event threads). A step is one wheel-speed message and everything the node does
between two of them (at 1 kHz a tenth of a torque and of a gear message, the diagnostics
timer).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bench.table import Row

ROOT = Path(__file__).resolve().parent.parent
PARAMS = ROOT / 'config' / 'gillespie_rwd.yaml'
DOMAIN_ID = 86
FRAME_ID = 'base_link'
OUTPUT_TOPICS = ('torque_cap', 'traction_state', 'wheel_loads', 'friction_estimate')
TYPED_CONVERSIONS = {'torque_sample': 'convert in', 'gear_sample': 'convert in',
                     'wheel_speed_sample': 'convert in', 'output_messages': 'convert out'}
"""The typed node's conversion functions (module globals of the node module, before raw CDR)."""
_CLOCK_TICKS_PER_S = os.sysconf('SC_CLK_TCK')


@dataclass
class Stage:
    """Durations of one stage [ns] and the timing overhead of the stages nested in it."""

    name: str
    durations_ns: list[int] = field(default_factory=list)
    nested_calls: int = 0

    def mean_ns(self, wrapper_ns: float) -> float:
        """Mean CPU time per call less the nested wrappers' share [ns]."""
        if not self.durations_ns:
            return 0.0
        nested = self.nested_calls / len(self.durations_ns)
        return max(0.0, statistics.fmean(self.durations_ns) - nested * wrapper_ns)


@dataclass
class Profiler:
    """The stages, the stack of stages running, and whether the window is open."""

    stages: dict[str, Stage] = field(default_factory=dict)
    stack: list[Stage] = field(default_factory=list)
    recording: bool = False
    top_level_calls: int = 0

    def stage(self, name: str) -> Stage:
        """The stage called ``name``, created on first use."""
        found = self.stages.get(name)
        if found is None:
            found = self.stages[name] = Stage(name)
        return found

    def wrap(self, name: str | Callable[..., str],
             function: Callable[..., Any]) -> Callable[..., Any]:
        """``function`` timed as stage ``name`` (or ``name(*arguments)``) while recording."""
        clock = time.thread_time_ns

        def timed(*arguments: Any, **keywords: Any) -> Any:
            if not self.recording:
                return function(*arguments, **keywords)
            stage = self.stage(name if isinstance(name, str) else name(*arguments))
            if self.stack:
                self.stack[-1].nested_calls += 1
            else:
                self.top_level_calls += 1
            self.stack.append(stage)
            start = clock()
            try:
                return function(*arguments, **keywords)
            finally:
                stage.durations_ns.append(clock() - start)
                self.stack.pop()
        return timed

    def reset(self) -> None:
        """Forget everything measured so far."""
        self.stages.clear()
        self.top_level_calls = 0


def _wrapper_cost_ns() -> float:
    """What one timing wrapper adds to the stage around it [ns] (median of many)."""
    profiler = Profiler(recording=True)
    inner = profiler.wrap('inner', lambda: None)
    outer_durations = []
    for _ in range(20_000):
        start = time.thread_time_ns()
        inner()
        outer_durations.append(time.thread_time_ns() - start)
    bare = []
    for _ in range(20_000):
        start = time.thread_time_ns()
        bare.append(time.thread_time_ns() - start)
    return statistics.fmean(outer_durations) - statistics.fmean(bare)


def _topic_of_entity(entity: Any) -> str:
    return str(entity.topic_name).rsplit('/', 1)[-1]


@contextmanager
def _instrumented(profiler: Profiler) -> Iterator[None]:
    """Class- and module-level wrappers in place; removed on exit."""
    from rclpy.publisher import Publisher

    import tract_estimator.ros.conversions as conversions
    import tract_estimator.ros.node as node_module
    from tract_estimator.runtime import Estimator

    topics: dict[int, str] = {}

    def publish_stage(publisher: Any, _message: Any) -> str:
        key = id(publisher)
        if key not in topics:
            topics[key] = f'publish {_topic_of_entity(publisher)}'
        return topics[key]

    patches: list[tuple[Any, str, Any]] = [(Publisher, 'publish', publish_stage)]
    patches += [(Estimator, method, f'estimator {method}')
                for method in ('on_wheel_speeds', 'on_engine_torque', 'on_gear')]
    patches += [(node_module, name, stage) for name, stage in TYPED_CONVERSIONS.items()
                if hasattr(node_module, name)]
    raw_input = getattr(conversions, 'RawInput', None)
    if raw_input is not None:  # the raw node: bound at construction, after these patches
        from tract_estimator.messages.outputs import OutputEncoder

        patches.append((raw_input, 'to_sample', 'convert in'))
        patches.append((OutputEncoder, 'encode', 'convert out'))
    saved = [(owner, name, owner.__dict__[name] if isinstance(owner, type)
              else getattr(owner, name)) for owner, name, _ in patches]
    try:
        for (owner, name, stage), (_, _, original) in zip(patches, saved, strict=True):
            setattr(owner, name, profiler.wrap(stage, original))
        yield
    finally:
        for owner, name, original in saved:
            setattr(owner, name, original)


def _cpu_ticks(pid: int) -> int:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return int(fields[11]) + int(fields[12])


@dataclass(frozen=True, slots=True)
class Profile:
    """Per-step costs of one run [us], by stage, plus what the window saw."""

    rate_hz: float
    steps: int
    per_step_us: dict[str, float]
    calls_per_step: dict[str, float]
    thread_cpu_us: float
    process_cpu_us: float
    received: dict[str, int]
    timing_us: float


def _target(name: str) -> Any:
    """The node under test, or the relay, built in this process."""
    if name == 'relay':
        from bench.relay import Relay

        return Relay()
    if name == 'lean':
        from bench.relay import LeanRelay

        return LeanRelay()
    from tract_estimator.ros.node import TractEstimatorNode

    return TractEstimatorNode()


def _counted(counter: list[int], callback: Callable[..., Any]) -> Callable[..., Any]:
    def count_one(*arguments: Any) -> Any:
        counter[0] += 1
        return callback(*arguments)
    return count_one


def _pin(cpu: int) -> None:
    if hasattr(os, 'sched_setaffinity') and len(os.sched_getaffinity(0)) > 1:
        os.sched_setaffinity(0, {cpu})


def profile(rate_hz: float, count: int, *, warmup: int = 500,
            target: str = 'node') -> Profile:
    """Run ``target`` (the node, or the relay) against the sender for ``warmup`` + ``count``."""
    os.environ['ROS_DOMAIN_ID'] = str(DOMAIN_ID)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    _pin(0)  # before rclpy starts its threads, so that they inherit the core
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.utilities import try_shutdown

    wrapper_ns = _wrapper_cost_ns()
    profiler = Profiler()
    namespace = f'/bench_profile_{os.getpid()}'  # apart from other runs in this domain
    sender = subprocess.Popen(
        [sys.executable, '-m', 'bench.node_profile', '--sender', '--rate', str(rate_hz),
         '--count', str(count + warmup), '--namespace', namespace], cwd=Path.cwd(),
        stdout=subprocess.PIPE, text=True, env=os.environ.copy())
    with _instrumented(profiler):
        rclpy.init(args=['node_profile', '--ros-args', '--params-file', str(PARAMS), '-r',
                         f'__ns:={namespace}'])
        node = _target(target)
        taken = [0]
        for subscription in node.subscriptions:
            topic = _topic_of_entity(subscription)
            callback = profiler.wrap(f'callback {topic}', subscription.callback)
            subscription.callback = _counted(taken, callback) if topic == 'wheel_speeds' else (
                callback)
        # Wakes the executor when the sender is done, also if inputs were lost.
        finished = node.create_guard_condition(lambda: None)
        watcher = threading.Thread(target=lambda: (sender.wait(), finished.trigger()),
                                   daemon=True)
        executor = SingleThreadedExecutor()
        original_take = executor._take_subscription
        executor._take_subscription = profiler.wrap(  # type: ignore[method-assign]
            lambda sub: f'take {_topic_of_entity(sub)}', original_take)
        executor.add_node(node)
        watcher.start()
        start_thread = start_process = start_steps = 0
        end_thread = end_process = end_steps = 0
        try:
            while sender.poll() is None:
                executor.spin_once()  # no timeout, as executor.spin(): no timer per wait
                if not profiler.recording and taken[0] >= warmup:
                    profiler.reset()
                    profiler.recording = True
                    start_thread, start_process = time.thread_time_ns(), _cpu_ticks(os.getpid())
                    start_steps = taken[0]
                elif profiler.recording and taken[0] >= warmup + count:
                    break
            end_thread, end_process = time.thread_time_ns(), _cpu_ticks(os.getpid())
            end_steps = taken[0]
            profiler.recording = False
            output, _ = sender.communicate(timeout=30.0)
        finally:
            if sender.poll() is None:
                sender.kill()
            executor.shutdown()
            node.destroy_node()
            try_shutdown()
    steps = max(1, end_steps - start_steps)
    thread_us = (end_thread - start_thread) / 1e3 / steps
    process_us = (end_process - start_process) / _CLOCK_TICKS_PER_S * 1e6 / steps
    per_step: dict[str, float] = {}
    calls: dict[str, float] = {}
    for name, stage in profiler.stages.items():
        calls[name] = len(stage.durations_ns) / steps
        per_step[name] = stage.mean_ns(wrapper_ns) / 1e3 * calls[name]
    return Profile(rate_hz=rate_hz, steps=steps, per_step_us=per_step, calls_per_step=calls,
                   thread_cpu_us=thread_us, process_cpu_us=process_us,
                   received=json.loads(output.strip().splitlines()[-1]),
                   timing_us=profiler.top_level_calls * wrapper_ns / 1e3 / steps)


def breakdown(result: Profile) -> list[tuple[str, float, float]]:
    """(stage, us per step, calls per step) rows, the executor's residual computed."""
    stages, calls = result.per_step_us, result.calls_per_step

    def total(prefix: str) -> float:
        return sum(value for name, value in stages.items() if name.startswith(prefix))

    def count(prefix: str) -> float:
        return sum(value for name, value in calls.items() if name.startswith(prefix))

    def outputs_only(values: dict[str, float]) -> float:
        return sum(value for name, value in values.items()
                   if name.startswith('publish') and 'diagnostics' not in name)

    callbacks = total('callback')
    inner = (total('estimator') + total('publish') + total('convert'))
    own_work = ('node: the callbacks\' own work, publishing excepted',
                max(0.0, callbacks - outputs_only(stages)),
                count('callback'))
    # Seen only where the node calls them from Python: the compiled path (ros/raw_path.py)
    # calls the estimator and the codecs in C, past these wrappers (one row says it all).
    detail = [
        ('node: convert in (raw: decode; typed: message to sample)', total('convert in'),
         count('convert in')),
        ('node: Estimator.on_wheel_speeds', total('estimator on_wheel_speeds'),
         count('estimator on_wheel_speeds')),
        ('node: Estimator.on_engine_torque and on_gear',
         total('estimator on_engine_torque') + total('estimator on_gear'),
         count('estimator on_engine_torque') + count('estimator on_gear')),
        ('node: convert out (raw: encode; typed: build messages)', total('convert out'),
         count('convert out')),
        ('node: rest of the callbacks (clock, diagnostics, lock, guard)',
         max(0.0, callbacks - inner), count('callback')),
    ] if count('estimator') > 0 else []
    return [
        ('executor: wait set, tasks, coroutines (residual)',
         result.thread_cpu_us - result.timing_us - total('take') - callbacks, 0.0),
        ('rclpy take (typed: + deserialise, to Python)', total('take'), count('take')),
        own_work,
        *detail,
        ('node: publish the outputs (typed: + to C, serialise)', outputs_only(stages),
         outputs_only(calls)),
        ('spin thread CPU, total', result.thread_cpu_us - result.timing_us, 0.0),
        ('middleware threads (process CPU - spin thread)',
         result.process_cpu_us - result.thread_cpu_us, 0.0),
    ]


def per_call_us(result: Profile, stage: str) -> float:
    """Mean CPU time of one call of ``stage`` [us] (NaN if it was never called)."""
    calls = result.calls_per_step.get(stage, 0.0)
    return result.per_step_us[stage] / calls if calls else float('nan')


def rows(node: Profile, relay: Profile, lean: Profile | None = None) -> list[Row]:
    """The node's breakdown against the relay's, stage by stage, as rows of the bench table.

    ``lean``: the relay without QoS-event handlers (``bench.relay --lean``), for one more row.
    """
    rate = node.rate_hz
    label = f'{rate / 1000:g} kHz' if rate >= 1000 else f'{rate:g} Hz'
    relay_stages = {name: value for name, value, _ in breakdown(relay)}
    table = []
    for name, value, _ in breakdown(node):
        baseline = relay_stages.get(name, 0.0)
        table.append(Row(f'profile {label}: {name} [us per step]', f'{value:.1f}',
                         f'{baseline:.1f} (relay)',
                         value / baseline if baseline > 0.05 else float('nan')))
    estimator = per_call_us(node, 'estimator on_wheel_speeds')
    total = node.thread_cpu_us - node.timing_us
    if estimator == estimator:  # measured: the node calls the estimator from Python
        table.append(Row(
            f'profile {label}: Estimator.on_wheel_speeds in the node [us per call]',
            f'{estimator:.1f}', f'{total:.1f} (node spin thread per step)',
            estimator / total if total > 0 else float('nan')))
    if lean is not None:
        lean_total = lean.thread_cpu_us - lean.timing_us
        table.append(Row(
            f'profile {label}: spin thread CPU, total, against the lean relay [us per '
            'step]', f'{total:.1f}', f'{lean_total:.1f} (lean relay)',
            total / lean_total if lean_total > 0 else float('nan')))
    return table


def run_in_child(rate_hz: float, count: int, *, warmup: int, target: str = 'node') -> Profile:
    """:func:`profile` in a fresh interpreter (it pins and initialises rclpy globally)."""
    completed = subprocess.run(
        [sys.executable, '-m', 'bench.node_profile', '--json', '--rate', str(rate_hz),
         '--count', str(count), '--warmup', str(warmup), '--target', target], cwd=ROOT,
        capture_output=True, text=True, check=False, timeout=300)
    if completed.returncode != 0:
        raise RuntimeError(f'node profile failed: {completed.stderr.strip()}')
    return Profile(**json.loads(completed.stdout.strip().splitlines()[-1]))


def format_profile(result: Profile) -> str:
    """The breakdown as a Markdown table."""
    lines = [f'rate {result.rate_hz:g} Hz, {result.steps} steps; outputs the sender received: '
             f'{result.received}; timing wrappers {result.timing_us:.1f} us per step (taken '
             f'out of the rows)', '',
             '| per wheel-speed step | CPU [us] | calls |', '| --- | ---: | ---: |']
    for name, value, calls in breakdown(result):
        lines.append(f'| {name} | {value:.1f} | {calls:.2f} |' if calls
                     else f'| {name} | {value:.1f} | |')
    estimator = per_call_us(result, 'estimator on_wheel_speeds')
    if estimator == estimator:  # measured (the node calls it from Python)
        lines += ['', f'Estimator.on_wheel_speeds in the node: {estimator:.1f} us per call']
    return '\n'.join(lines)


def _send(rate_hz: float, count: int, namespace: str) -> int:
    """The sender child: inputs as raw CDR, outputs counted; prints the counts as JSON."""
    _pin(1)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from rclpy.utilities import try_shutdown
    from tract_estimator_msgs.msg import (
        EngineTorque,
        FrictionEstimate,
        GearState,
        TorqueCap,
        TractionState,
        WheelLoads,
        WheelSpeeds,
    )

    from tract_estimator.messages.cdr import (
        encode_engine_torque,
        encode_gear_state,
        encode_wheel_quad,
    )

    rclpy.init(args=['node_profile_sender'])
    node = rclpy.create_node('node_profile_sender', namespace=namespace)
    inputs = qos_profile_sensor_data
    torque = node.create_publisher(EngineTorque, 'engine_torque', inputs)
    gear = node.create_publisher(GearState, 'gear', inputs)
    speeds = node.create_publisher(WheelSpeeds, 'wheel_speeds', inputs)
    received = dict.fromkeys(OUTPUT_TOPICS, 0)
    reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)

    def counter(topic: str) -> Callable[[bytes], None]:
        def count_one(_data: bytes) -> None:
            received[topic] += 1
        return count_one

    subscriptions = [node.create_subscription(message_type, topic, counter(topic), reliable,
                                              raw=True)
                     for topic, message_type in zip(OUTPUT_TOPICS, (
                         TorqueCap, TractionState, WheelLoads, FrictionEstimate), strict=True)]
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + 30.0
    while (time.monotonic() < deadline
           and not (all(pub.get_subscription_count() for pub in (torque, gear, speeds))
                    and all(sub.get_publisher_count() for sub in subscriptions[:3]))):
        executor.spin_once(timeout_sec=0.05)
    executor.spin_once(timeout_sec=0.3)
    period_ns = round(1e9 / rate_hz)
    side_every = max(1, round(rate_hz / 100.0))
    start = time.perf_counter_ns()
    stamp = time.time_ns()
    for index in range(count):
        deadline_ns = start + index * period_ns
        while (delay_ns := deadline_ns - time.perf_counter_ns()) > 0:
            executor.spin_once(timeout_sec=delay_ns * 1e-9)
        stamp = max(time.time_ns(), stamp + 1)
        if index % side_every == 0:
            torque.publish(encode_engine_torque(stamp, FRAME_ID, 120.0))
            gear.publish(encode_gear_state(stamp, FRAME_ID, 2))
        speeds.publish(encode_wheel_quad(stamp, FRAME_ID, (40.0, 40.1, 41.5, 41.8)))
    end = time.monotonic() + 0.5
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    print(json.dumps(received), flush=True)
    executor.shutdown()
    node.destroy_node()
    try_shutdown()
    return 0


def main(argv: list[str] | None = None) -> int:
    """Profile the node at each rate asked for and print the breakdowns."""
    parser = argparse.ArgumentParser(prog='python -m bench.node_profile', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--rate', type=float, action='append',
                        help='wheel-speed rate [Hz] (repeatable; default 1000)')
    parser.add_argument('--count', type=int, default=5000,
                        help='wheel-speed messages measured (after 500 of warm-up)')
    parser.add_argument('--warmup', type=int, default=500,
                        help='wheel-speed messages before the measurement starts')
    parser.add_argument('--json', action='store_true',
                        help='print each profile as one line of JSON instead of a table')
    parser.add_argument('--target', choices=('node', 'relay', 'lean'), default='node',
                        help='what to profile: the node (default), the bench relay, or '
                             'the relay without QoS-event handlers (lean)')
    parser.add_argument('--sender', action='store_true', help=argparse.SUPPRESS)
    parser.add_argument('--namespace', default='', help=argparse.SUPPRESS)
    options = parser.parse_args(argv)
    rates = options.rate or [1000.0]
    if options.sender:
        return _send(rates[0], options.count, options.namespace)
    for rate_hz in rates:
        result = profile(rate_hz, options.count, warmup=options.warmup,
                         target=options.target)
        if options.json:
            print(json.dumps(dataclasses.asdict(result)), flush=True)
        else:
            print(format_profile(result), flush=True)
            print()
    return 0


if __name__ == '__main__':
    sys.exit(main())

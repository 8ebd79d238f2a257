"""Helpers of the node tests: an rclpy context with executors spinning in threads, a probe node.

The ``ros`` fixture (``tests/conftest.py``) builds a :class:`Ros` in the test's own ROS domain,
from the one allocator of the test suite (:func:`tests.ros_fixtures.next_test_domain_id`), with
``ROS_AUTOMATIC_DISCOVERY_RANGE=OFF`` unless the test asks for LOCALHOST: DDS never leaves the
process or machine.
"""

from __future__ import annotations

import math
import random
import signal
import subprocess
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.utilities import try_shutdown
from std_msgs.msg import Header
from tract_estimator_msgs.msg import (
    EngineTorque,
    GearState,
    TorqueCap,
    TractionState,
    WheelLoads,
    WheelSpeeds,
)

REPO_ROOT = Path(__file__).resolve().parents[2]
CONFIG_DIR = REPO_ROOT / 'config'
RWD_CONFIG = CONFIG_DIR / 'gillespie_rwd.yaml'

def wait_until(predicate: Callable[[], bool], timeout_s: float = 5.0) -> bool:
    """Poll ``predicate`` every 5 ms until it holds or ``timeout_s`` passes; its last value."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.005)
    return predicate()


def stamp(nanoseconds: int) -> Time:
    """A builtin_interfaces/Time from integer nanoseconds."""
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


@dataclass
class Probe:
    """A test node that publishes the node's inputs and records its outputs.

    Output subscriptions are reliable with a deep queue so that none is lost on the test side.
    """

    node: Node
    depth: int = 2000
    speeds_topic: str = 'wheel_speeds'
    wheel_loads: list[WheelLoads] = field(default_factory=list)
    traction_state: list[TractionState] = field(default_factory=list)
    torque_cap: list[TorqueCap] = field(default_factory=list)
    diagnostics: list[DiagnosticArray] = field(default_factory=list)

    def __post_init__(self) -> None:
        """Create the input publishers and output subscriptions."""
        node = self.node
        self.torque_pub = node.create_publisher(EngineTorque, 'engine_torque',
                                                qos_profile_sensor_data)
        self.gear_pub = node.create_publisher(GearState, 'gear', qos_profile_sensor_data)
        self.speeds_pub = node.create_publisher(WheelSpeeds, self.speeds_topic,
                                                qos_profile_sensor_data)
        reliable = QoSProfile(depth=self.depth, reliability=ReliabilityPolicy.RELIABLE)
        self.subscriptions = [
            node.create_subscription(WheelLoads, 'wheel_loads', self.wheel_loads.append,
                                     reliable),
            node.create_subscription(TractionState, 'traction_state',
                                     self.traction_state.append, reliable),
            node.create_subscription(TorqueCap, 'torque_cap', self.torque_cap.append, reliable),
            node.create_subscription(DiagnosticArray, '/diagnostics', self.diagnostics.append,
                                     QoSProfile(depth=100,
                                                reliability=ReliabilityPolicy.RELIABLE)),
        ]

    def connected(self) -> bool:
        """Whether every publisher and subscription of the probe has matched the node."""
        return (all(pub.get_subscription_count() > 0
                    for pub in (self.torque_pub, self.gear_pub, self.speeds_pub))
                and all(sub.get_publisher_count() > 0 for sub in self.subscriptions))

    def publish_inputs(self, *, stamp_ns: int, torque_nm: float | None = None,
                       gear: int | None = None,
                       speeds_radps: tuple[float, float, float, float] | None = None,
                       frame_id: str = 'base_link') -> None:
        """Publish the given inputs, all stamped ``stamp_ns``; wheel speeds last."""
        header = Header(stamp=stamp(stamp_ns), frame_id=frame_id)
        if torque_nm is not None:
            self.torque_pub.publish(EngineTorque(header=header, torque_nm=torque_nm))
        if gear is not None:
            self.gear_pub.publish(GearState(header=header, gear=gear))
        if speeds_radps is not None:
            front_left, front_right, rear_left, rear_right = speeds_radps
            self.speeds_pub.publish(WheelSpeeds(header=header, front_left=front_left,
                                                front_right=front_right, rear_left=rear_left,
                                                rear_right=rear_right))

    def outputs_for(self, stamp_ns: int) -> tuple[WheelLoads, TractionState, TorqueCap] | None:
        """The three outputs stamped ``stamp_ns``, once all have arrived."""
        loads = [msg for msg in list(self.wheel_loads) if _ns(msg.header.stamp) == stamp_ns]
        states = [msg for msg in list(self.traction_state) if _ns(msg.header.stamp) == stamp_ns]
        caps = [msg for msg in list(self.torque_cap) if _ns(msg.header.stamp) == stamp_ns]
        if not (loads and states and caps):
            return None
        return loads[-1], states[-1], caps[-1]

    def wait_outputs(self, stamp_ns: int, timeout_s: float = 5.0
                     ) -> tuple[WheelLoads, TractionState, TorqueCap]:
        """The three outputs stamped ``stamp_ns``; fails the test after ``timeout_s``."""
        assert wait_until(lambda: self.outputs_for(stamp_ns) is not None, timeout_s), (
            f'no outputs stamped {stamp_ns} within {timeout_s} s')
        outputs = self.outputs_for(stamp_ns)
        assert outputs is not None
        return outputs


def _ns(time_msg: Time) -> int:
    return time_msg.sec * 1_000_000_000 + time_msg.nanosec


class Ros:
    """One isolated rclpy context with executors spinning in threads; cleaned up at teardown."""

    def __init__(self, domain_id: int) -> None:
        """Remember the domain; contexts are created by :meth:`init`."""
        self.domain_id = domain_id
        self.context: Context | None = None
        self._executors: list[tuple[SingleThreadedExecutor, threading.Thread]] = []
        self._nodes: list[Node] = []

    def init(self, args: list[str] | None = None) -> Context:
        """Initialise this test's context with ROS command-line ``args`` (program name first)."""
        self.context = Context()
        rclpy.init(args=args, context=self.context, domain_id=self.domain_id)
        return self.context

    def spin(self, *nodes: Node) -> None:
        """Spin ``nodes`` in one SingleThreadedExecutor on a background thread."""
        executor = SingleThreadedExecutor(context=self.context)
        for node in nodes:
            executor.add_node(node)
            self._nodes.append(node)
        thread = threading.Thread(target=executor.spin, daemon=True)
        thread.start()
        self._executors.append((executor, thread))

    def probe(self, namespace: str = '', speeds_topic: str = 'wheel_speeds') -> Probe:
        """A probe node in ``namespace`` (not spun yet)."""
        return Probe(Node('probe', namespace=namespace, context=self.context),
                     speeds_topic=speeds_topic)

    def close(self) -> None:
        """Stop the executors, destroy the nodes and shut the context down."""
        # Join the spin threads before the context goes: an executor still waiting on a shut
        # down context raises RCLError in its thread.
        for executor, _thread in self._executors:
            executor.shutdown(timeout_sec=2.0)
        for _executor, thread in self._executors:
            thread.join(timeout=2.0)
        for node in self._nodes:
            node.destroy_node()
        if self.context is not None:
            try_shutdown(context=self.context)


def assert_close(actual: float, expected: float, tolerance: float = 1e-6) -> None:
    """``actual`` equals ``expected`` within ``tolerance`` (absolute and relative); inf == inf."""
    if math.isinf(expected):
        assert actual == expected
        return
    assert math.isclose(actual, expected, rel_tol=tolerance, abs_tol=tolerance), (
        f'{actual!r} != {expected!r}')


def caught_signals(pid: int) -> int:
    """The SigCgt mask of a process: which signals it has handlers for (Linux /proc)."""
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('SigCgt:'):
            return int(line.split()[1], 16)
    return 0


def wait_for_stop_handlers(process: subprocess.Popen[str], timeout_s: float) -> None:
    """Wait until ``process`` catches SIGTERM: Python does not, only the package's stop handler.

    Returns early if the process ended or has no /proc entry; the caller checks the outcome.
    """
    bit = 1 << (signal.SIGTERM - 1)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and process.poll() is None:
        try:
            if caught_signals(process.pid) & bit:
                return
        except FileNotFoundError:
            return
        time.sleep(0.001)


def stop_at_random_early_times(commands: Sequence[Sequence[str]], env: dict[str, str],
                               trials: int, seed: int, max_delay_s: float,
                               timeout_s: float) -> list[tuple[str, float, int, str]]:
    """Start each command in turn, SIGINT or SIGTERM it a random time after its stop handler.

    Every process must exit 0 with no traceback and at most one ``stopped by`` line; returns
    (signal, delay, exit code, output) per trial for the caller's checks.
    """
    chooser = random.Random(seed)
    outcomes: list[tuple[str, float, int, str]] = []
    for trial in range(trials):
        stop = (signal.SIGINT, signal.SIGTERM)[trial % 2]
        delay_s = chooser.uniform(0.0, max_delay_s)
        process = subprocess.Popen(list(commands[trial % len(commands)]), env=env,
                                   cwd=REPO_ROOT, stdout=subprocess.PIPE,
                                   stderr=subprocess.STDOUT, text=True)
        wait_for_stop_handlers(process, timeout_s)
        time.sleep(delay_s)
        process.send_signal(stop)
        try:
            output, _ = process.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            process.kill()
            output, _ = process.communicate()
            pytest.fail(f'{stop.name} after {delay_s:.3f} s: no exit\n{output}')
        outcome = (stop.name, round(delay_s, 3), process.returncode, output)
        outcomes.append(outcome)
        assert process.returncode == 0, outcome
        assert 'Traceback' not in output and 'KeyboardInterrupt' not in output, outcome
        assert len([line for line in output.splitlines() if 'stopped by' in line]) <= 1, outcome
    return outcomes

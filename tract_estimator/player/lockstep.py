"""The live player: the node process driven over DDS one step at a time.

``tract replay --live`` (:mod:`tract_estimator.replay.live`) and ``tract prototype --live``
(:mod:`tract_estimator.prototype.live`) both run the estimator node as its own process
(:class:`~tract_estimator.player.process.NodeProcess`) and play inputs to it through one
:class:`LockstepPlayer`: a node of this process, in an rclpy context of its own, that publishes
``/clock`` and the step's ``engine_torque`` and ``gear``, then its ``wheel_speeds``, each as CDR
bytes (a bag's recorded bytes, or :mod:`tract_estimator.messages.cdr`'s), and waits for the
node's outputs stamped like the wheel speeds before the next step. Its endpoints have the
node's QoS (:mod:`tract_estimator.ros.qos`); the outputs it subscribes to are those of
:data:`tract_estimator.messages.outputs.OUTPUTS`, taken as raw bytes.

What the player does for both:

* start-up: the node starts after the player's endpoints exist; the player waits until every
  publisher has matched a subscription of the node and every subscription a publisher
  (:func:`unmatched`), then gives discovery :attr:`LiveSettings.settle_s` more, because each
  side sees the match on its own and a best-effort sample sent before the node's side has
  matched is dropped;
* pacing: :class:`InputPacer` keeps :data:`INPUT_SETTLE_S` between a step's last other input
  and its wheel speeds (see below);
* the answer: :func:`await_answer` spins until every output is in, sends the step again
  after :attr:`LiveSettings.resend_after_s` (a best-effort sample may be lost), gives up after
  :attr:`LiveSettings.response_timeout_s`, and stops when the node exits or the caller asks;
* teardown: the node is stopped with SIGINT (killed after ``stop_timeout_s``), its exit code
  and output kept, then the player's node, executor and context are destroyed, also when
  leaving on an error.

Every failure is a :class:`~tract_estimator.player.errors.LiveRunError`.

**Cross-topic order.** DDS orders the samples of one writer, not those of different topics: the
node's middleware can hand it a step's ``wheel_speeds`` before the ``engine_torque`` or ``gear``
published just before them, and the node then answers with the previous torque or gear. On an
idle machine that was not seen; with several test suites on two cores it was, about once in
three full runs of the replay tests. Whether the node's subscription has received a sample
cannot be asked (and ``wait_for_all_acked`` on reliable inputs blocked indefinitely with
rmw_fastrtps 8.4 here), so the player leaves :data:`INPUT_SETTLE_S` between a step's last other
input and its wheel speeds. That makes a reordering much less likely, not impossible.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any, Protocol, Self, TypeVar

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock

from tract_estimator.messages.layouts import header_stamp_ns
from tract_estimator.messages.outputs import OUTPUTS
from tract_estimator.messages.topics import topic_name
from tract_estimator.player.errors import LiveRunError, NodeProcessError
from tract_estimator.player.process import STOP_TIMEOUT_S, NodeProcess
from tract_estimator.ros.conversions import (
    INPUT_MESSAGE_TYPES,
    OUTPUT_MESSAGE_TYPES,
    OutputMessage,
    record_from_messages,
    time_msg,
)
from tract_estimator.ros.qos import CLOCK_QOS, DIAGNOSTICS_QOS, INPUT_QOS, OUTPUT_QOS
from tract_estimator.runtime import InputName, OutputRecord

if TYPE_CHECKING:
    from rclpy.publisher import Publisher
    from rclpy.subscription import Subscription

INPUT_SETTLE_S = 0.001
"""Least time between a step's last ``engine_torque``/``gear`` and its ``wheel_speeds`` [s].

DDS does not order samples across topics (see the module's notes), so the other inputs get this
head start on the wheel speeds that the node answers. Time the player spends in between anyway
(writing the bag, decoding) counts towards it. 1 ms is half a lock-step round trip here; 0
turns the pause off.
"""

DIAGNOSTICS_TOPIC = '/diagnostics'
"""Where the node reports (absolute: a namespace does not move it)."""

SPIN_S = 0.01
"""Longest single spin while waiting [s]: how often the node's exit and a stop request are
checked while nothing arrives (anything that arrives ends the spin at once)."""

_ANSWERED_MEMORY = 64
"""How many answered stamps are remembered to drop late duplicates of resent steps by.

A resent step's second answer reaches the player before the next step's (each output topic is
reliable and ordered, and the next step is sent only after the answer), so a few suffice."""

T = TypeVar('T')


@dataclass(frozen=True, slots=True)
class LiveSettings:
    """How a live run starts the node and paces the steps (both live players share these).

    Attributes:
        namespace: Namespace of the node and its topics; None for the caller's choice (a
            replay: the bag's only input namespace; the prototype: ``/tract_prototype``).
        response_timeout_s: Longest wait for the node's answer to one step, resends
            included [s].
        resend_after_s: Wait after which a step (its clock, inputs and wheel speeds) is sent
            again, in case a best-effort sample was lost [s].
        startup_timeout_s: Longest wait for the node to start and match every topic [s].
        settle_s: Time given to discovery after the topics matched on this side, before the
            first message [s]: matching is seen on each side separately, and a sample sent
            before the node's side has matched would be dropped.
        input_settle_s: Least time between a step's last torque or gear message and its
            wheel speeds [s] (:data:`INPUT_SETTLE_S`): DDS does not order samples across
            topics; 0 for no pause.
        record_diagnostics: Also collect the node's ``/diagnostics``.
        executor: The node's ``--executor``.
        stop_timeout_s: Longest wait for the node to exit after SIGINT before it is killed [s].
        ros_args: More ``--ros-args`` for the node (remaps, ``-p`` overrides).
    """

    namespace: str | None = None
    response_timeout_s: float = 10.0
    resend_after_s: float = 1.0
    startup_timeout_s: float = 30.0
    settle_s: float = 0.3
    input_settle_s: float = INPUT_SETTLE_S
    record_diagnostics: bool = False
    executor: str = 'single'
    stop_timeout_s: float = STOP_TIMEOUT_S
    ros_args: tuple[str, ...] = ()


class Announcing(Protocol):
    """What :func:`unmatched` asks of a publisher (an rclpy ``Publisher``)."""

    def get_subscription_count(self) -> int:
        """How many subscriptions have matched it."""
        ...


class Listening(Protocol):
    """What :func:`unmatched` asks of a subscription (an rclpy ``Subscription``)."""

    @property
    def topic_name(self) -> str:
        """Its topic."""
        ...

    def get_publisher_count(self) -> int:
        """How many publishers have matched it."""
        ...


def unmatched(publishers: Mapping[str, Announcing],
              subscriptions: Iterable[Listening]) -> list[str]:
    """What has not matched yet, as this side sees it; empty once everything has.

    The publishers (by their key) without a subscription, then the subscriptions (by topic)
    without a publisher.
    """
    missing = [name for name, publisher in publishers.items()
               if publisher.get_subscription_count() < 1]
    missing += [subscription.topic_name for subscription in subscriptions
                if subscription.get_publisher_count() < 1]
    return missing


def spin_until(deadline: float, spin: Callable[[float], None], *,
               clock: Callable[[], float] = time.monotonic) -> None:
    """Call ``spin(remaining)`` until ``clock()`` reaches ``deadline`` [s]."""
    while (remaining := deadline - clock()) > 0.0:
        spin(remaining)


class InputPacer:
    """Keeps ``settle_s`` between a step's other inputs and its wheel speeds.

    Call :meth:`sent_input` after publishing an ``engine_torque`` or ``gear`` and
    :meth:`before_wheel_speeds` just before publishing ``wheel_speeds`` (or the ``/clock`` that
    goes with it); the latter spins until ``settle_s`` has passed since the former, if it has
    not already.

    Args:
        spin: Does the caller's ROS work for at most the given time [s].
        settle_s: The pause [s]; 0 for none.
        clock: The time [s]; ``time.monotonic`` unless a test drives it.
    """

    def __init__(self, spin: Callable[[float], None], settle_s: float = INPUT_SETTLE_S, *,
                 clock: Callable[[], float] = time.monotonic) -> None:
        """Nothing is due before the first input."""
        if not settle_s >= 0.0:
            raise ValueError(f'input settle time {settle_s!r} s: must be >= 0')
        self.spin, self.settle_s, self.clock = spin, settle_s, clock
        self._due: float | None = None

    def sent_input(self) -> None:
        """An input other than wheel speeds was just published."""
        if self.settle_s > 0.0:
            self._due = self.clock() + self.settle_s

    def before_wheel_speeds(self) -> None:
        """Wait out what remains of the pause after the last other input, if anything."""
        if self._due is not None:
            spin_until(self._due, self.spin, clock=self.clock)
            self._due = None


def await_answer(take: Callable[[], T | None], *, exited: Callable[[], Exception | None],
                 spin: Callable[[float], None], timeout_s: float, resend_after_s: float,
                 resend: Callable[[], None], timed_out: Callable[[int], Exception],
                 should_stop: Callable[[], bool] | None = None, spin_s: float = SPIN_S,
                 clock: Callable[[], float] = time.monotonic) -> T | None:
    """Spin until ``take()`` gives the answer to the step just sent; None on a stop request.

    Args:
        take: The answer once it is complete, else None.
        exited: The error to raise once the node has exited; None while it runs.
        spin: Does the caller's ROS work for at most the given time [s].
        timeout_s: Longest wait, resends included [s].
        resend_after_s: Wait after which ``resend()`` sends the step again [s], and again
            after as long each time.
        resend: Sends the step again.
        timed_out: The error to raise after ``timeout_s``, given how often the step was sent.
        should_stop: Polled while waiting; when it returns True the wait returns None.
        spin_s: Longest single spin [s]: how often the node and ``should_stop`` are checked
            while nothing arrives.
        clock: The time [s]; ``time.monotonic`` unless a test drives it.

    Raises:
        Exception: ``exited()`` or ``timed_out(sends)``.
    """
    now = clock()
    give_up, resend_at = now + timeout_s, now + resend_after_s
    sends = 1
    while True:
        answer = take()
        if answer is not None:
            return answer
        if should_stop is not None and should_stop():
            return None
        error = exited()
        if error is not None:
            raise error
        now = clock()
        if now > give_up:
            raise timed_out(sends)
        if now > resend_at:
            resend()
            sends += 1
            resend_at = now + resend_after_s
        spin(spin_s)


@dataclass(frozen=True, slots=True)
class Answer:
    """The node's outputs for one step.

    Attributes:
        stamp_ns: Their common header stamp [ns].
        data: The CDR bytes of each output as received, by relative topic name (rmw_fastrtps
            pads them with up to 3 zero bytes to a multiple of 4).
        messages: The same, decoded (rclpy messages).
    """

    stamp_ns: int
    data: Mapping[str, bytes]
    messages: Mapping[str, OutputMessage]

    def record(self, *, engine_torque_nm: float, gear: int) -> OutputRecord:
        """The output record the messages describe (torque and gear are the sender's)."""
        return record_from_messages(self.messages, engine_torque_nm=engine_torque_nm,
                                    gear=gear)


@dataclass(frozen=True, slots=True)
class InputRoute:
    """Where and as what the player publishes one input.

    Attributes:
        topic: The absolute topic the node subscribes to it on.
        message_type: Its rclpy class (the player publishes CDR bytes of that type).
        stamped: Whether it has a header; the node stamps one without at receipt with its
            clock, so its ``/clock`` goes first by the sender's ``settle_s``.
    """

    topic: str
    message_type: type[Any]
    stamped: bool = True


def default_routes(namespace: str) -> dict[InputName, InputRoute]:
    """The estimator's own messages on their relative names under ``namespace``."""
    return {name: InputRoute(topic_name(namespace, name.value), message_type)
            for name, message_type in INPUT_MESSAGE_TYPES.items()}


@dataclass(frozen=True, slots=True)
class _Sent:
    """One input of the current step, kept for a resend."""

    name: InputName
    clock_ns: int
    data: bytes


class RawPublisher(Protocol):
    """What the sender asks of a publisher (an rclpy ``Publisher``)."""

    def publish(self, msg: Clock | bytes) -> None:
        """Send one message: a ``/clock`` message, or an input's CDR bytes."""
        ...


class StepSender:
    """Publishes a step's inputs, each after ``/clock``, and sends the whole step again.

    Every input goes out as ``/clock`` at its sim time, then its CDR bytes; the wheel speeds
    no sooner than ``settle_s`` after the step's last torque or gear (:class:`InputPacer`), and
    an input without a header (which the node stamps with its clock at receipt) ``settle_s``
    after its ``/clock``, for the clock to reach the node first (DDS does not order topics).

    Args:
        publishers: ``'/clock'`` and one publisher per input, by input name.
        spin: Does the caller's ROS work for at most the given time [s].
        settle_s: The pause before the wheel speeds [s]; 0 for none.
        clock: The time [s]; ``time.monotonic`` unless a test drives it.
        headerless: The inputs without a header.
    """

    def __init__(self, publishers: Mapping[str, RawPublisher], *,
                 spin: Callable[[float], None], settle_s: float = INPUT_SETTLE_S,
                 clock: Callable[[], float] = time.monotonic,
                 headerless: frozenset[InputName] = frozenset()) -> None:
        """Nothing is sent before the first :meth:`send`."""
        self.publishers = publishers
        self.pacer = InputPacer(spin, settle_s, clock=clock)
        self.headerless = headerless
        self._spin, self._settle_s, self._clock = spin, settle_s, clock
        self._step: list[_Sent] = []

    def send(self, name: InputName, clock_ns: int, data: bytes) -> None:
        """Publish ``/clock`` at ``clock_ns`` [ns], then ``data``; it joins the current step."""
        sent = _Sent(name, clock_ns, data)
        self._step.append(sent)
        self._publish(sent)

    def resend(self) -> None:
        """Publish every input of the current step again, in order, paced as before."""
        for sent in self._step:
            self._publish(sent)

    def end_step(self) -> None:
        """The current step is answered: the next :meth:`send` starts a new one."""
        self._step = []

    def _publish(self, sent: _Sent) -> None:
        wheel_speeds = sent.name is InputName.WHEEL_SPEEDS
        if wheel_speeds:
            self.pacer.before_wheel_speeds()
        self.publishers['/clock'].publish(Clock(clock=time_msg(sent.clock_ns)))
        if sent.name in self.headerless and self._settle_s > 0.0:
            spin_until(self._clock() + self._settle_s, self._spin, clock=self._clock)
        self.publishers[sent.name.value].publish(sent.data)
        if not wheel_speeds:
            self.pacer.sent_input()


def _domain_id(env: Mapping[str, str] | None) -> int | None:
    value = (env if env is not None else os.environ).get('ROS_DOMAIN_ID', '')
    return int(value) if value.strip().isdigit() else None


class LockstepPlayer:
    """The node process and the player node that feeds it, one step at a time.

    Use it as a context manager: entering starts everything and waits until the node is
    matched (:meth:`start`); leaving stops the node and destroys the player (:meth:`close`),
    after which :attr:`node_exit_code` and :attr:`node_output` say how the node ended.

    Args:
        params_file: The node's ROS parameter file (``--params-file``).
        namespace: Namespace of the node and of every input and output topic (``''`` or ``/``
            for the root).
        settings: Timeouts, pacing, diagnostics and the node's options (its ``namespace`` is
            not read: ``namespace`` is).
        env: Environment of the node process (``os.environ`` when None); nothing ROS-specific
            is forced. The player uses the same ``ROS_DOMAIN_ID``; its discovery range is
            this process's environment.
        should_stop: Polled while waiting (start-up, answers); when it returns True the wait
            ends (:meth:`await_answer` returns None).
        node_name: Name of the player node.
        routes: The topic and type of each input (:func:`default_routes` when None: the
            estimator's own messages under ``namespace``), those the node's ``inputs.*`` name.

    Attributes:
        resent_steps: Steps sent again because no answer came within ``resend_after_s``.
        node_exit_code: The node's exit code once stopped (0 is clean); None before.
        node_output: What the node wrote to standard output and error, once stopped.
    """

    def __init__(self, params_file: str | os.PathLike[str], namespace: str, *,
                 settings: LiveSettings | None = None, env: Mapping[str, str] | None = None,
                 should_stop: Callable[[], bool] | None = None,
                 node_name: str = 'tract_player',
                 routes: Mapping[InputName, InputRoute] | None = None) -> None:
        """Prepare the node's command line; nothing starts before :meth:`start`."""
        self.settings = settings = settings or LiveSettings()
        self.namespace = namespace
        self.routes = dict(routes) if routes is not None else default_routes(namespace)
        self.params_file = Path(params_file)
        node_namespace = topic_name(namespace, 'x')[:-2] or '/'
        self.process = NodeProcess(
            params_file, env=env, executor=settings.executor,
            stop_timeout_s=settings.stop_timeout_s,
            ros_args=('-p', 'use_sim_time:=true', '-r', f'__ns:={node_namespace}',
                      *settings.ros_args))
        self._env = env
        self._should_stop = should_stop or (lambda: False)
        self._node_name = node_name
        self._context: Context | None = None
        self._node: Node | None = None
        self._executor: SingleThreadedExecutor | None = None
        self._publishers: dict[str, Publisher] = {}  # filled by start(); the sender's too
        self._subscriptions: list[Subscription] = []
        self._received: dict[str, dict[int, tuple[bytes, OutputMessage]]] = {
            output.topic: {} for output in OUTPUTS}
        self._answered: dict[int, None] = {}
        self._diagnostics: list[bytes] = []
        self._sender = StepSender(
            self._publishers, spin=self.spin, settle_s=settings.input_settle_s,
            headerless=frozenset(name for name, route in self.routes.items()
                                 if not route.stamped))
        self.resent_steps = 0
        self.node_exit_code: int | None = None
        self.node_output = ''

    def __enter__(self) -> Self:
        """Start the node and the player, matched and ready."""
        try:
            self.start()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 traceback: TracebackType | None) -> None:
        """Stop the node and destroy the player, also when leaving on an exception."""
        self.close()

    def start(self) -> None:
        """Create the player's endpoints, start the node and wait until both sides match.

        Raises:
            NodeRefusedError: The node exited at start-up refusing its parameters (its output
                says why).
            NodeProcessError: The node could not be started, exited otherwise, or did not
                match every topic within ``startup_timeout_s``.
        """
        settings = self.settings
        self._context = context = Context()
        # No arguments: rcl would read this process's own (a `tract replay --remap FROM:=TO`
        # as a legacy remap rule of the player).
        rclpy.init(args=[], context=context, domain_id=_domain_id(self._env),
                   signal_handler_options=SignalHandlerOptions.NO)
        self._node = node = Node(self._node_name, context=context,
                                 start_parameter_services=False, enable_rosout=False)
        self._executor = SingleThreadedExecutor(context=context)
        self._executor.add_node(node)
        namespace = self.namespace
        self._publishers['/clock'] = node.create_publisher(Clock, '/clock', CLOCK_QOS)
        for name, route in self.routes.items():
            self._publishers[name.value] = node.create_publisher(
                route.message_type, route.topic, INPUT_QOS)
        self._subscriptions = [
            node.create_subscription(OUTPUT_MESSAGE_TYPES[output.type_name],
                                     topic_name(namespace, output.topic),
                                     self._collector(output.topic, output.type_name),
                                     OUTPUT_QOS, raw=True)
            for output in OUTPUTS]
        if settings.record_diagnostics:
            self._subscriptions.append(node.create_subscription(
                DiagnosticArray, DIAGNOSTICS_TOPIC, self._diagnostics.append, DIAGNOSTICS_QOS,
                raw=True))
        process = self.process
        process.start()
        stop = self._should_stop
        try:
            # A stop request ends the wait too; the caller then stops at once.
            process.wait_until(lambda: not self.unmatched() or stop(), spin=self.spin,
                               timeout_s=settings.startup_timeout_s,
                               what='matched by the player')
        except NodeProcessError as err:
            if process.poll() is not None:
                raise
            raise NodeProcessError(
                f'the tract_estimator node did not match {", ".join(self.unmatched())} within '
                f'{settings.startup_timeout_s:g} s (parameter file {self.params_file}; the same '
                f'ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE in both processes?)') from err
        spin_until(time.monotonic() + settings.settle_s, self.spin)

    def _collector(self, relative: str, type_name: str) -> Callable[[bytes], None]:
        received = self._received[relative]
        message_type = OUTPUT_MESSAGE_TYPES[type_name]

        def collect(data: bytes) -> None:
            message = deserialize_message(data, message_type)
            stamp = header_stamp_ns(message)
            if stamp not in self._answered:  # a late duplicate of a resent step is dropped
                received.setdefault(stamp, (data, message))
        return collect

    def unmatched(self) -> list[str]:
        """The player's topics that have not matched the node's yet, as this side sees them."""
        return unmatched(self._publishers, self._subscriptions)

    def spin(self, timeout_s: float) -> None:
        """Run the callbacks that are ready, waiting at most ``timeout_s`` [s]."""
        if self._executor is not None:
            self._executor.spin_once(timeout_sec=timeout_s)

    def send(self, name: InputName, clock_ns: int, data: bytes) -> None:
        """Publish ``/clock`` at ``clock_ns``, then one input's CDR bytes; part of the step.

        Wheel speeds wait until ``input_settle_s`` has passed since the last torque or gear;
        :meth:`await_answer` then waits for the node's answer to them.

        Args:
            name: Which input.
            clock_ns: The sim time that goes with it [ns] (a bag's log time, an instant).
            data: The message, CDR with its encapsulation header.
        """
        self._sender.send(name, clock_ns, data)

    def take_answer(self, stamp_ns: int | None) -> Answer | None:
        """The outputs stamped ``stamp_ns`` once all are in (the first complete set if None)."""
        received = self._received
        complete = set.intersection(*(set(by_stamp) for by_stamp in received.values()))
        if stamp_ns is None:
            if not complete:
                return None
            stamp_ns = min(complete)
        elif stamp_ns not in complete:
            return None
        self._answered[stamp_ns] = None
        if len(self._answered) > _ANSWERED_MEMORY:
            del self._answered[next(iter(self._answered))]
        taken = {relative: by_stamp.pop(stamp_ns) for relative, by_stamp in received.items()}
        return Answer(stamp_ns=stamp_ns,
                      data={relative: data for relative, (data, _) in taken.items()},
                      messages={relative: message for relative, (_, message) in taken.items()})

    def await_answer(self, stamp_ns: int | None, *, what: str) -> Answer | None:
        """The node's answer to the step sent since the last answer; None on a stop request.

        Args:
            stamp_ns: The stamp of the answer (that of the wheel speeds); None to take the
                first complete set (wheel speeds stamped 0 are answered on the node's clock).
            what: The step, for error messages (``the wheel_speeds message at log time ...``).

        Raises:
            NodeProcessError: The node exited.
            LiveRunError: No answer within ``response_timeout_s``, resends included.
        """
        settings, process, sender = self.settings, self.process, self._sender

        def resend() -> None:
            sender.resend()
            self.resent_steps += 1

        def exited() -> NodeProcessError | None:
            if process.poll() is None:
                return None
            return process.exit_error(f'before answering {what}')

        def timed_out(sends: int) -> LiveRunError:
            return LiveRunError(
                f'the tract_estimator node did not answer {what} within '
                f'{settings.response_timeout_s:g} s, sent {sends} times (parameter file '
                f'{self.params_file}); it said:\n{process.output_tail()}')

        try:
            return await_answer(
                lambda: self.take_answer(stamp_ns), exited=exited, spin=self.spin,
                timeout_s=settings.response_timeout_s, resend_after_s=settings.resend_after_s,
                resend=resend, timed_out=timed_out, should_stop=self._should_stop)
        finally:
            sender.end_step()

    def take_diagnostics(self) -> list[bytes]:
        """The ``/diagnostics`` messages (CDR) received since the last call."""
        received = list(self._diagnostics)
        self._diagnostics.clear()
        return received

    def close(self) -> None:
        """Stop the node (keeping its exit code and output), destroy the player; idempotent."""
        process = self.process
        if process.pid is not None:
            self.node_exit_code = process.stop()
            self.node_output = process.output()
        process.close()
        if self._executor is not None and self._node is not None:
            self._executor.remove_node(self._node)
        if self._node is not None:
            self._node.destroy_node()
            self._node = None
        if self._executor is not None:
            self._executor.shutdown()
            self._executor = None
        if self._context is not None:
            self._context.try_shutdown()
            self._context.destroy()
            self._context = None

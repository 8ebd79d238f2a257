"""The node's work per message of its own input types, compiled with mypyc with the estimator.

A raw subscription hands the node each message as CDR bytes. :class:`RawInputPath` does the
rest in one compiled call: it reads the node clock (the receipt time, which stamps
zero-stamped inputs and which /diagnostics measures rates and ages on), decodes the fixed
layout (:class:`~tract_estimator.messages.cdr.LayoutCodec`), counts the input for
/diagnostics (:class:`InputActivity`), runs the estimator under the node's lock, and for wheel
speeds publishes the outputs' CDR bytes: the torque cap encoded and published first, then the
other topics (a torque controller waits for the cap only; the bytes are those of
:class:`~tract_estimator.messages.outputs.OutputEncoder`, in :data:`OUTPUTS` order).

The module holds no rclpy object of its own, so it compiles with the estimator
(:mod:`tract_estimator.compiled`): the node hands it its publishers' ``publish``, its clock's
rcl handle, and functions for what is rare (bytes the fixed layout declines, which rclpy's
deserializer reads; the node clock going back; a callback error, logged by the node).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from typing import Any, Final

from tract_estimator.compiled import register_pickling
from tract_estimator.messages.cdr import LayoutCodec
from tract_estimator.messages.outputs import OutputEncoder
from tract_estimator.runtime.estimator import (
    Estimator,
    EstimatorOutput,
    GearSample,
    TorqueSample,
    WheelSpeedSample,
)

Sample = TorqueSample | GearSample | WheelSpeedSample
_NS_PER_S: Final = 1_000_000_000

FallbackDecoder = Callable[[bytes, int], tuple[Sample, str]]
"""A sample and frame id from bytes the fixed layout declined, and the receipt time [ns]; it
raises (the node's ``InputDecodeError``) for bytes that are no message of the type."""


class InputActivity:
    """Receipts of one input on the node clock, for /diagnostics.

    Attributes:
        received_in_period: Messages received since the last report.
        last_receipt_ns: Node-clock time of the last receipt [ns], None before the first.
    """

    received_in_period: int
    last_receipt_ns: int | None

    def __init__(self, received_in_period: int = 0, last_receipt_ns: int | None = None) -> None:
        """Set the fields (written out for mypyc: see :mod:`tract_estimator.compiled`)."""
        self.received_in_period = received_in_period
        self.last_receipt_ns = last_receipt_ns

    def on_input(self, now_ns: int) -> None:
        """Count a message received at node-clock time ``now_ns`` [ns]."""
        self.received_in_period += 1
        self.last_receipt_ns = now_ns


class OutputActivity:
    """The outputs published, for /diagnostics.

    Attributes:
        published: Sets of outputs published since the start.
        last_output: The latest, None before the first.
        min_margin: The smallest finite traction margin since the last report (inf: none).
    """

    published: int
    last_output: EstimatorOutput | None
    min_margin: float

    def __init__(self) -> None:
        """Nothing published yet."""
        self.published = 0
        self.last_output = None
        self.min_margin = float('inf')

    def on_output(self, output: EstimatorOutput) -> None:
        """Count a published set of outputs and track the smallest margin."""
        self.published += 1
        self.last_output = output
        margin = output.record.margin
        if margin == margin and margin < self.min_margin:  # NaN: no margin
            self.min_margin = margin


class ReceiptClock:
    """The node clock at receipt [ns], watching it for going back.

    The node clock is rclpy's ROS clock: the system time, or the ``/clock`` time while
    ``use_sim_time`` is on. Reading it through rclpy's rcl handle costs about 1 us in a loop
    and 10 us when the caches are cold, as they are between two inputs of the node; the system
    time (``time.time_ns``, the ``CLOCK_REALTIME`` that rcl's system clock reads too) costs a
    tenth of that. So the system time is read directly while the node clock is not on sim time
    (:meth:`follow`, which the node calls whenever ``use_sim_time`` may have changed), and the
    rcl handle otherwise.

    Args:
        clock_handle: The rcl clock of the node (``Node.get_clock().handle``: the one the
            TimeSource switches to sim time with ``use_sim_time``).
        estimator: Its ``settings.max_future_s`` is how far back the clock may go unnoticed.
        on_clock_back: Called with how far it went back [ns] and the new time [ns] when it goes
            back by more than that.
        sim_time: Whether the node clock is on sim time now.
    """

    def __init__(self, clock_handle: Any, estimator: Estimator,
                 on_clock_back: Callable[[int, int], None], *, sim_time: bool) -> None:
        """Start with no receipt."""
        self._handle = clock_handle
        self._estimator = estimator
        self._on_clock_back = on_clock_back
        self._sim_time = sim_time
        self._last_ns = -1
        self._any = False

    @property
    def sim_time(self) -> bool:
        """Whether the clock is read through rcl (the node clock on sim time)."""
        return self._sim_time

    def follow(self, sim_time: bool) -> None:
        """The node clock is on sim time (True) or on the system time (False) from now on."""
        self._sim_time = sim_time

    def now_ns(self) -> int:
        """The node clock now [ns] (what ``Clock.now()`` reads, without its Time object)."""
        if not self._sim_time:
            return time.time_ns()
        handle = self._handle
        with handle:
            now_ns: int = handle.get_now().nanoseconds
        return now_ns

    def receipt_ns(self) -> int:
        """The node clock now [ns], calling ``on_clock_back`` if it went back too far."""
        now_ns = self.now_ns()
        last_ns = self._last_ns
        if self._any and last_ns - now_ns > self._estimator.settings.max_future_s * _NS_PER_S:
            self._on_clock_back(last_ns - now_ns, now_ns)
        self._last_ns = now_ns
        self._any = True
        return now_ns


def decode_torque(codec: LayoutCodec, data: bytes,
                  receipt_ns: int) -> tuple[TorqueSample, str] | None:
    """An ``EngineTorque`` sample and frame id from CDR; None if the fixed layout declines it.

    Zero stamps take the receipt time. A frame id with a NUL in it is declined too: rclpy cuts
    it there, and the general decoder gives rclpy's reading.
    """
    stamp_ns, frame_id, values = codec.decoded(data)  # stamp -1: not this layout
    if stamp_ns < 0 or '\x00' in frame_id:
        return None
    return TorqueSample(stamp_ns or receipt_ns, float(values[0])), frame_id


def decode_gear(codec: LayoutCodec, data: bytes,
                receipt_ns: int) -> tuple[GearSample, str] | None:
    """A ``GearState`` sample and frame id from CDR; None if the fixed layout declines it."""
    stamp_ns, frame_id, values = codec.decoded(data)  # stamp -1: not this layout
    if stamp_ns < 0 or '\x00' in frame_id:
        return None
    return GearSample(stamp_ns or receipt_ns, int(values[0])), frame_id


def decode_wheel_speeds(codec: LayoutCodec, data: bytes,
                        receipt_ns: int) -> tuple[WheelSpeedSample, str] | None:
    """A ``WheelSpeeds`` sample and frame id from CDR; None if the fixed layout declines it."""
    stamp_ns, frame_id, values = codec.decoded(data)  # stamp -1: not this layout
    if stamp_ns < 0 or '\x00' in frame_id:
        return None
    return WheelSpeedSample(stamp_ns or receipt_ns, (
        float(values[0]), float(values[1]), float(values[2]), float(values[3]))), frame_id


class RawInputPath:
    """The node's callbacks for its three inputs as CDR bytes, and the outputs' publishing.

    Args:
        estimator: The node's estimator (reconfigured in place on a parameter update).
        lock: Held around each call into the estimator (parameter updates take it too).
        clock: The receipt clock.
        codecs: The fixed layouts of ``EngineTorque``, ``GearState`` and ``WheelSpeeds``.
        fallbacks: For each of them in that order, the decoder of what the layout declines.
        activity: The /diagnostics counters of each input, in that order.
        outputs: The /diagnostics counters of the outputs.
        encoder: The outputs' encoder (publishing order: the cap first).
        publishers: Each output topic's ``publish``, in the encoder's order.
        on_error: Called with the input's name and the exception when a callback fails; the
            node counts and logs it (a callback never raises into the executor).
    """

    def __init__(self, *, estimator: Estimator, lock: threading.Lock, clock: ReceiptClock,
                 codecs: tuple[LayoutCodec, LayoutCodec, LayoutCodec],
                 fallbacks: tuple[FallbackDecoder, FallbackDecoder, FallbackDecoder],
                 activity: tuple[InputActivity, InputActivity, InputActivity],
                 outputs: OutputActivity, encoder: OutputEncoder,
                 publishers: Sequence[Callable[[bytes], object]],
                 on_error: Callable[[str, Exception], None]) -> None:
        """Keep what each callback needs."""
        self._estimator = estimator
        self._lock = lock
        self._clock = clock
        self._torque_codec, self._gear_codec, self._speeds_codec = codecs
        self._torque_fallback, self._gear_fallback, self._speeds_fallback = fallbacks
        self._torque_activity, self._gear_activity, self._speeds_activity = activity
        self._outputs = outputs
        self._encoder = encoder
        self._publishers = list(publishers)
        if len(self._publishers) != len(encoder.outputs):
            raise ValueError(f'{len(self._publishers)} publishers for '
                             f'{len(encoder.outputs)} output topics')
        self._on_error = on_error

    def on_engine_torque(self, data: bytes) -> None:
        """An ``engine_torque`` message's bytes into the estimator."""
        try:
            now_ns = self._clock.receipt_ns()
            decoded = decode_torque(self._torque_codec, data, now_ns)
            sample = decoded[0] if decoded is not None else self._torque_fallback(data, now_ns)[0]
            if not isinstance(sample, TorqueSample):
                raise TypeError(f'engine_torque decoded to {type(sample).__name__}')
            # Bytes that are no message raise above: a callback error, not an input received
            # (its rate and age are of messages).
            self._torque_activity.on_input(now_ns)
            with self._lock:
                self._estimator.on_engine_torque(sample)
        except Exception as err:  # noqa: BLE001 -- a callback must never take the node down
            self._on_error('engine_torque', err)

    def on_gear(self, data: bytes) -> None:
        """A ``gear`` message's bytes into the estimator."""
        try:
            now_ns = self._clock.receipt_ns()
            decoded = decode_gear(self._gear_codec, data, now_ns)
            sample = decoded[0] if decoded is not None else self._gear_fallback(data, now_ns)[0]
            if not isinstance(sample, GearSample):
                raise TypeError(f'gear decoded to {type(sample).__name__}')
            self._gear_activity.on_input(now_ns)
            with self._lock:
                self._estimator.on_gear(sample)
        except Exception as err:  # noqa: BLE001 -- a callback must never take the node down
            self._on_error('gear', err)

    def on_wheel_speeds(self, data: bytes) -> None:
        """A ``wheel_speeds`` message's bytes into the estimator, and its outputs published."""
        try:
            now_ns = self._clock.receipt_ns()
            decoded = decode_wheel_speeds(self._speeds_codec, data, now_ns)
            if decoded is not None:
                sample, frame_id = decoded
            else:
                fallback, frame_id = self._speeds_fallback(data, now_ns)
                if not isinstance(fallback, WheelSpeedSample):
                    raise TypeError(f'wheel_speeds decoded to {type(fallback).__name__}')
                sample = fallback
            self._speeds_activity.on_input(now_ns)
            with self._lock:
                output = self._estimator.on_wheel_speeds(sample)
            self.publish(output, frame_id)
        except Exception as err:  # noqa: BLE001 -- a callback must never take the node down
            self._on_error('wheel_speeds', err)

    def publish(self, output: EstimatorOutput, frame_id: str) -> None:
        """Publish one set of outputs, the cap encoded and sent before the others."""
        self._encoder.encode_into(output.record, frame_id, self._publishers)
        self._outputs.on_output(output)


register_pickling(globals())

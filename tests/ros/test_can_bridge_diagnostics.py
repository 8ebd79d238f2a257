"""The CAN bridge's diagnostic status: levels and values from snapshots of its counts."""

from __future__ import annotations

from collections import Counter

import pytest
from diagnostic_msgs.msg import DiagnosticStatus

from tract_estimator.can import DecodeCounts
from tract_estimator.ros.can_bridge_diagnostics import BridgeDiagnostics, BridgeSnapshot
from tract_estimator.runtime import InputName

SIGNALS = ('GAS_PEDAL.ETQREAL', 'GEAR_PACKET.SPORT_GEAR', 'WHEEL_SPEEDS.WHEEL_SPEED_FL')
S = 1_000_000_000


def _snapshot(*, frames: int = 10, seen_ns: int | None = 9 * S, bus_errors: int = 0,
              callback_errors: int = 0, decode_errors: int = 0,
              gear_codes: Counter[str] | None = None) -> BridgeSnapshot:
    counts = DecodeCounts(frames=frames, decoded=frames, decode_errors=decode_errors,
                          last_decode_error='WHEEL_SPEEDS (0xAA), 2 bytes: short' if
                          decode_errors else '',
                          gear_codes_skipped=gear_codes or Counter())
    seen = {} if seen_ns is None else dict.fromkeys(SIGNALS, seen_ns)
    return BridgeSnapshot(counts=counts, last_value_ns=seen, bus_errors=bus_errors,
                          last_bus_error='Network is down' if bus_errors else '',
                          callback_errors=callback_errors,
                          published=dict.fromkeys(InputName, 3))


def _diagnostics() -> BridgeDiagnostics:
    return BridgeDiagnostics(name='/tract_can_bridge: CAN inputs', hardware_id='socketcan:can0',
                             signals=SIGNALS, signal_timeout_s=0.5, period_start_ns=9 * S)


def test_fresh_signals_are_ok_with_rates_and_ages() -> None:
    """Every signal seen 0.2 s ago, no problem: OK, the frame rate over the period."""
    status = _diagnostics().report(_snapshot(seen_ns=int(9.8 * S)), now_ns=10 * S)
    assert status.level == DiagnosticStatus.OK
    values = {item.key: item.value for item in status.values}
    assert values['frame rate [Hz]'] == '10.00'
    assert values['GAS_PEDAL.ETQREAL age [s]'] == '0.200'
    assert values['wheel_speeds published'] == '3'
    assert status.hardware_id == 'socketcan:can0'


@pytest.mark.parametrize(('snapshot', 'level', 'phrase'), [
    pytest.param(_snapshot(seen_ns=None), DiagnosticStatus.WARN,
                 'stale signals: GAS_PEDAL.ETQREAL (never)', id='never-seen'),
    pytest.param(_snapshot(seen_ns=8 * S), DiagnosticStatus.WARN,
                 'stale signals: GAS_PEDAL.ETQREAL (2.00 s)', id='too-old'),
    pytest.param(_snapshot(seen_ns=int(9.9 * S), decode_errors=2), DiagnosticStatus.WARN,
                 '2 decode error(s): WHEEL_SPEEDS (0xAA)', id='decode-errors'),
    pytest.param(_snapshot(seen_ns=int(9.9 * S), gear_codes=Counter({'D': 4})),
                 DiagnosticStatus.WARN, '4 gear code(s) not in the map (D)', id='gear-codes'),
    pytest.param(_snapshot(seen_ns=int(9.9 * S), bus_errors=1), DiagnosticStatus.ERROR,
                 '1 bus read error(s): Network is down', id='bus-error'),
    pytest.param(_snapshot(seen_ns=None, callback_errors=1), DiagnosticStatus.ERROR,
                 '1 frame(s) failed to publish', id='callback-error'),
])
def test_levels(snapshot: BridgeSnapshot, level: bytes, phrase: str) -> None:
    """Stale or problems since the last report: WARN; bus or callback errors: ERROR."""
    status = _diagnostics().report(snapshot, now_ns=10 * S)
    assert status.level == level
    assert phrase in status.message


def test_problems_count_per_period() -> None:
    """Decode errors of an earlier period do not keep the level at WARN."""
    diagnostics = _diagnostics()
    first = diagnostics.report(_snapshot(seen_ns=int(9.9 * S), decode_errors=1), now_ns=10 * S)
    second = diagnostics.report(_snapshot(seen_ns=int(10.9 * S), decode_errors=1,
                                          frames=20), now_ns=11 * S)
    assert first.level == DiagnosticStatus.WARN
    assert second.level == DiagnosticStatus.OK
    assert '10 frames' in second.message

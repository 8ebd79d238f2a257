"""Topic names and message types of ``docs/interfaces.md``, plus the simulator's truth topics.

Names are relative, as the node uses them; :func:`topic_name` puts them under a namespace the
way a recorded bag shows them (``/wheel_speeds`` in the root namespace, ``/car1/wheel_speeds``
under ``/car1``).
"""

from __future__ import annotations

from tract_estimator.runtime.adapters import InputType

# The input types are defined with the adapters that read them (and every other type an input
# may come in); the names are the same strings.
ENGINE_TORQUE_TYPE: str = InputType.ENGINE_TORQUE.value
GEAR_STATE_TYPE: str = InputType.GEAR_STATE.value
WHEEL_SPEEDS_TYPE: str = InputType.WHEEL_SPEEDS.value
WHEEL_LOADS_TYPE = 'tract_estimator_msgs/msg/WheelLoads'
TRACTION_STATE_TYPE = 'tract_estimator_msgs/msg/TractionState'
TORQUE_CAP_TYPE = 'tract_estimator_msgs/msg/TorqueCap'
FRICTION_ESTIMATE_TYPE = 'tract_estimator_msgs/msg/FrictionEstimate'

INPUT_TOPICS: dict[str, str] = {
    'engine_torque': ENGINE_TORQUE_TYPE,
    'gear': GEAR_STATE_TYPE,
    'wheel_speeds': WHEEL_SPEEDS_TYPE,
}
"""The estimator's inputs: relative topic name -> message type."""

OUTPUT_TOPICS: dict[str, str] = {
    'wheel_loads': WHEEL_LOADS_TYPE,
    'traction_state': TRACTION_STATE_TYPE,
    'torque_cap': TORQUE_CAP_TYPE,
    'friction_estimate': FRICTION_ESTIMATE_TYPE,
}
"""The estimator's outputs: relative topic name -> message type."""

TRUTH_TOPICS: dict[str, str] = {
    'truth/wheel_loads': WHEEL_LOADS_TYPE,
    'truth/traction_state': TRACTION_STATE_TYPE,
}
"""Ground truth the simulator records beside the inputs: relative topic name -> type.

``truth/wheel_loads`` holds the true normal loads. ``truth/traction_state`` holds the true
ground force of the driven wheels (``drive_force_n``), the core's traction limit at the true
friction (``traction_limit_n``, and ``margin`` from both), the true speed and acceleration, the
true friction under the driven wheels (``friction_coefficient``) and the true slip of each
wheel (``slip_ratio``); ``status`` is always OK.
"""


def type_short_name(type_name: str) -> str:
    """``pkg/msg/Type`` or ``pkg/Type`` -> ``pkg/Type``, to compare names from any writer."""
    parts = type_name.split('/')
    return f'{parts[0]}/{parts[-1]}' if len(parts) >= 2 else type_name


def topic_name(namespace: str, relative: str) -> str:
    """The absolute topic of ``relative`` under ``namespace`` (``''`` or ``/`` for the root)."""
    stripped = namespace.strip('/')
    return f'/{stripped}/{relative}' if stripped else f'/{relative}'

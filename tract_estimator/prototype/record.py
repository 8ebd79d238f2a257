"""A closed-loop run as a rosbag2-compatible MCAP bag.

Topics (root namespace), one message per control instant unless said otherwise, all stamped
with the instant's stamp (``SIM_EPOCH_NS`` + simulated time):

* inputs as the estimator got them: ``engine_torque`` (the torque the engine delivered),
  ``gear`` (on change and every 0.1 s), ``wheel_speeds``;
* the estimator's outputs for them: ``wheel_loads``, ``traction_state``, ``torque_cap`` (the
  node's own messages in a ``--live`` run);
* the simulator's truth: ``truth/wheel_loads``, ``truth/traction_state`` (as ``tract sim``);
* the loop: ``controller/driver_torque`` (the driver's request) and ``controller/torque_command``
  (the controller's command, held until the next instant), both
  ``tract_estimator_msgs/msg/EngineTorque``.

Log times add a fixed delay per topic to the stamp, as in ``tract sim`` bags: torque 0.2 ms,
gear 0.3 ms, wheel speeds, outputs and truth 0.5 ms, the controller's topics 0.6 ms. The bag
replays with ``tract replay``, which recomputes the three outputs from the inputs.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from tract_estimator.bag.mcap_bag import BagWriter, OfferedQos
from tract_estimator.messages.cdr import (
    encode_engine_torque,
    encode_gear_state,
    encode_torque_cap,
    encode_traction_state,
    encode_wheel_quad,
)
from tract_estimator.messages.topics import (
    ENGINE_TORQUE_TYPE,
    INPUT_TOPICS,
    OUTPUT_TOPICS,
    TRUTH_TOPICS,
    topic_name,
)

if TYPE_CHECKING:
    from tract_estimator.prototype.loop import ClosedLoopRun

FRAME_ID = 'base_link'

CONTROLLER_TOPICS: dict[str, str] = {
    'controller/driver_torque': ENGINE_TORQUE_TYPE,
    'controller/torque_command': ENGINE_TORQUE_TYPE,
}
"""What the closed loop adds to a bag: relative topic name -> message type."""

_DELAY_NS = {'engine_torque': 200_000, 'gear': 300_000, 'wheel_speeds': 500_000,
             'controller': 600_000}


def write_run_bag(run: ClosedLoopRun, path: str | os.PathLike[str]) -> Path:
    """Write ``run`` to the MCAP file ``path`` (its directory must exist) and return it.

    Raises:
        BagError: The file cannot be written.
    """
    target = Path(path)
    with BagWriter(target) as writer:
        ids = {}
        for topics, qos in ((INPUT_TOPICS, OfferedQos.SENSOR_DATA),
                            (OUTPUT_TOPICS, OfferedQos.RELIABLE),
                            (TRUTH_TOPICS, OfferedQos.RELIABLE),
                            (CONTROLLER_TOPICS, OfferedQos.RELIABLE)):
            for name, type_name in topics.items():
                ids[name] = writer.add_topic(topic_name('', name), type_name, qos=qos)
        for sample in run.samples:
            stamp, sim, state = sample.stamp_ns, sample.sim, sample.state
            writer.write(ids['engine_torque'], stamp + _DELAY_NS['engine_torque'],
                         encode_engine_torque(stamp, FRAME_ID, sim.engine_torque_nm))
            if sample.gear_sent is not None:
                writer.write(ids['gear'], stamp + _DELAY_NS['gear'],
                             encode_gear_state(stamp, FRAME_ID, sample.gear_sent))
            wheel_log = stamp + _DELAY_NS['wheel_speeds']
            writer.write(ids['wheel_speeds'], wheel_log,
                         encode_wheel_quad(stamp, FRAME_ID, sim.wheel_speeds_radps))
            writer.write(ids['wheel_loads'], wheel_log,
                         encode_wheel_quad(stamp, FRAME_ID, state.wheel_loads_n))
            writer.write(ids['traction_state'], wheel_log, encode_traction_state(
                stamp, FRAME_ID, drive_force_n=state.drive_force_n,
                traction_limit_n=state.traction_limit_n, margin=state.margin,
                speed_mps=state.speed_mps, accel_mps2=state.accel_mps2,
                friction_coefficient=state.friction_coefficient, slip_ratio=state.slip_ratio,
                status=int(state.status)))
            writer.write(ids['torque_cap'], wheel_log, encode_torque_cap(
                stamp, FRAME_ID, state.torque_cap_nm, state.cap_active))
            writer.write(ids['truth/wheel_loads'], wheel_log,
                         encode_wheel_quad(stamp, FRAME_ID, sim.loads_n))
            limit = sim.traction_limit_n
            writer.write(ids['truth/traction_state'], wheel_log, encode_traction_state(
                stamp, FRAME_ID, drive_force_n=sim.drive_force_n, traction_limit_n=limit,
                margin=1.0 - sim.drive_force_n / limit if limit else 1.0,
                speed_mps=sim.speed_mps, accel_mps2=sim.accel_mps2,
                friction_coefficient=sim.friction_coefficient, slip_ratio=sim.slip_ratio,
                status=0))
            controller_log = stamp + _DELAY_NS['controller']
            writer.write(ids['controller/driver_torque'], controller_log,
                         encode_engine_torque(stamp, FRAME_ID, sample.driver_torque_nm))
            writer.write(ids['controller/torque_command'], controller_log,
                         encode_engine_torque(stamp, FRAME_ID, sample.command_nm))
    return target

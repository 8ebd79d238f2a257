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
from tract_estimator.messages.cdr import encode
from tract_estimator.messages.layouts import LAYOUTS
from tract_estimator.messages.outputs import OUTPUTS, encode_outputs
from tract_estimator.messages.topics import ENGINE_TORQUE_TYPE, topic_name
from tract_estimator.sim.record import FRAME_ID, SampleWriter

if TYPE_CHECKING:
    from tract_estimator.prototype.loop import ClosedLoopRun

CONTROLLER_TOPICS: dict[str, str] = {
    'controller/driver_torque': ENGINE_TORQUE_TYPE,
    'controller/torque_command': ENGINE_TORQUE_TYPE,
}
"""What the closed loop adds to a bag: relative topic name -> message type."""

CONTROLLER_DELAY_NS = 600_000
"""Log time of the controller's topics after the instant's stamp [ns]."""


def write_run_bag(run: ClosedLoopRun, path: str | os.PathLike[str]) -> Path:
    """Write ``run`` to the MCAP file ``path`` (its directory must exist) and return it.

    Raises:
        BagError: The file cannot be written.
    """
    target = Path(path)
    torque_layout = LAYOUTS[ENGINE_TORQUE_TYPE]
    with BagWriter(target) as writer:
        samples = SampleWriter(writer)
        outputs = {output.topic: writer.add_topic(topic_name('', output.topic),
                                                  output.type_name, qos=OfferedQos.RELIABLE)
                   for output in OUTPUTS}
        controller = {name: writer.add_topic(topic_name('', name), type_name,
                                             qos=OfferedQos.RELIABLE)
                      for name, type_name in CONTROLLER_TOPICS.items()}
        for sample in run.samples:
            stamp = sample.stamp_ns
            wheel_log = samples.write(sample.sim, stamp, gear_sent=sample.gear_sent is not None)
            for relative, data in encode_outputs(sample.state, FRAME_ID).items():
                writer.write(outputs[relative], wheel_log, data)
            controller_log = stamp + CONTROLLER_DELAY_NS
            for name, torque in (('controller/driver_torque', sample.driver_torque_nm),
                                 ('controller/torque_command', sample.command_nm)):
                writer.write(controller[name], controller_log,
                             encode(torque_layout, stamp, FRAME_ID, (torque,)))
    return target

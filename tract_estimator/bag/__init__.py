"""rosbag2-compatible MCAP bags and the tools' output files.

A writer that leaves a whole file or none, a lenient reader (a summary, or a linear scan of a
file without one), a repair for damaged or unfinished files, all on MCAP records of our own
(:mod:`~tract_estimator.bag.mcap_format`); and :mod:`~tract_estimator.bag.output`, through
which every output file of the tools is written. It knows message types only by name and
schema text (from :mod:`tract_estimator.messages`); decoding a message goes through
``mcap_ros2`` or the fixed-layout CDR codecs.
"""

from __future__ import annotations

from tract_estimator.bag.errors import BagError, OutputError
from tract_estimator.bag.mcap_bag import (
    BagChannel,
    BagMessage,
    BagReader,
    BagWriter,
    MessageDecoder,
    OfferedQos,
)
from tract_estimator.bag.output import AtomicOutput, OutputSet, atomic_output, check_output
from tract_estimator.bag.repair import RepairSummary, repair_bag

__all__ = ['AtomicOutput', 'BagChannel', 'BagError', 'BagMessage', 'BagReader', 'BagWriter',
           'MessageDecoder', 'OfferedQos', 'OutputError', 'OutputSet', 'RepairSummary',
           'atomic_output', 'check_output', 'repair_bag']

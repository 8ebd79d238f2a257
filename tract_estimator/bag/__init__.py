"""rosbag2-compatible MCAP bags: a writer that always leaves a valid file, and a lenient reader.

It knows message types only by name and schema text (from :mod:`tract_estimator.messages`);
decoding a message goes through ``mcap_ros2`` or the fixed-layout CDR codecs.
"""

from __future__ import annotations

from tract_estimator.bag.errors import BagError
from tract_estimator.bag.mcap_bag import BagChannel, BagMessage, BagReader, BagWriter, OfferedQos

__all__ = ['BagChannel', 'BagError', 'BagMessage', 'BagReader', 'BagWriter', 'OfferedQos']

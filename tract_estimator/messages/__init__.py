"""The interface's messages without rclpy: topic names and types, CDR codecs, definitions.

:mod:`topics` names the topics of the contract and their types, :mod:`cdr` encodes and decodes
the package's fixed-layout messages byte for byte as rmw does, and :mod:`definitions` reads the
installed ``.msg`` texts and type hashes that bags record.
"""

from __future__ import annotations

"""Errors of the message layer."""

from __future__ import annotations


class MessageDefinitionError(ValueError):
    """A message type whose definition or type hash is not installed, or a malformed name."""

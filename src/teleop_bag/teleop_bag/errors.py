"""The exception types of teleop_bag."""
from __future__ import annotations

__all__ = ["BagRecoverError", "MessageDefinitionNotFoundError"]


class MessageDefinitionNotFoundError(LookupError):
    """A message type's .msg (or type description) file could not be found."""


class BagRecoverError(Exception):
    """A file that is no MCAP bag at all, or a copy that cannot be written (one line)."""

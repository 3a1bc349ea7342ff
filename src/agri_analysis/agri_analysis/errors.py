"""Exceptions of agri_analysis. Each names the bag (or directory) and the problem."""

from agri_common.errors import AgriError


class BagError(AgriError, ValueError):
    """A path is not a readable rosbag2 bag (missing, not a bag, truncated, unreadable)."""


class MissingTopicError(BagError):
    """A bag lacks a topic the report needs."""


class ReportError(AgriError, OSError):
    """The report cannot be written (output directory not writable)."""


class RecorderError(AgriError, RuntimeError):
    """A bag cannot be created or written (existing path, unknown topic, closed bag)."""


class MessageDefinitionError(AgriError, LookupError):
    """No message definition was found for a type; the message names the type and where it looked."""


class BoundError(AgriError, ValueError):
    """The coverage bound cannot be computed (bad formation parameters); the message names the field."""

"""Exceptions of agri_analysis. Each names the bag (or directory) and the problem."""

from agri_common.errors import AgriError


class BagError(AgriError, ValueError):
    """A path is not a readable rosbag2 bag (missing, not a bag, truncated, unreadable)."""


class MissingTopicError(BagError):
    """A bag lacks a topic the report needs."""


class ReportError(AgriError, OSError):
    """The report cannot be written (output directory not writable)."""

"""Exceptions of the simulator. Each subclasses a builtin and AgriError."""

from agri_common.errors import AgriError


class SimConfigError(AgriError, ValueError):
    """A simulator parameter is non-physical (dt <= 0, rates not commensurate, bad shapes, ...).

    The message names the parameter (and the file when there is one) and the problem.
    """


class SimCommandError(AgriError, ValueError):
    """A command given to the simulator core is malformed (wrong count, NaN or inf)."""

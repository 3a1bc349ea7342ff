"""Exceptions of the formation stage. Each subclasses a builtin and AgriError."""

from agri_common.errors import AgriError


class FormationConfigError(AgriError, ValueError):
    """A formation or mission parameter is invalid (spacing <= 0, too many drones, ...)."""


class FormationError(AgriError, ValueError):
    """The fan-out cannot meet a constraint (clearance, separation, field) for a plan.

    The message names the drone, the constraint and where it fails.
    """

"""Exceptions of the planner. Each subclasses a builtin and agri_common's AgriError.

Field problems are :class:`agri_common.errors.FieldError` (raised by the loaders);
this module adds the errors of planning itself.
"""

from agri_common.errors import AgriError


class PlannerError(AgriError, ValueError):
    """Planning failed: a start inside a keep-out, an unreachable target, a bad route.

    The message names the field file (when there is one) and the problem.
    """


class ApfConfigError(PlannerError):
    """An APF gain, radius or step is non-physical (NaN, zero, negative)."""


class PlannerConfigError(PlannerError):
    """A planner option (swath, speed, acceleration, margins, method) is invalid."""

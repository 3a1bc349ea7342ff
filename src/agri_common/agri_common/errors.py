"""Exceptions shared by the agri cores. Each subclasses a builtin so callers can
catch either the specific error or the builtin family."""


class AgriError(Exception):
    """Base of every agri_common error."""


class FieldError(AgriError, ValueError):
    """A field description is malformed or physically impossible.

    The message names the file (when there is one) and the problem.
    """


class TrajectoryError(AgriError, ValueError):
    """A trajectory is malformed: empty, non-finite, or time not increasing."""


class VehicleParamsError(AgriError, ValueError):
    """A vehicle parameter is non-physical (mass <= 0, negative inertia, ...)."""


class CoverageError(AgriError, ValueError):
    """A coverage computation was asked of invalid input (resolution <= 0, ...)."""

"""Exceptions of agri_smc_controller. Each subclasses a builtin and AgriError."""

from agri_common.errors import AgriError


class ControllerConfigError(AgriError, ValueError):
    """A controller gain or limit is invalid (non-positive gain, unknown method, ...).

    The message names the parameter (and the file when there is one) and the problem.
    """


class RuntimeInputError(AgriError, ValueError):
    """A state or reference handed to the controller runtime is unusable."""

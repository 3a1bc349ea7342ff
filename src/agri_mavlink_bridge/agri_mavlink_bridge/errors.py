"""Exceptions of the MAVLink bridge. Each subclasses a builtin and AgriError."""

from agri_common.errors import AgriError


class BridgeConfigError(AgriError, ValueError):
    """A bridge parameter is invalid (rate below 10 Hz, unknown autopilot, ...)."""


class SigningKeyError(AgriError, ValueError):
    """A signing key file is missing, unreadable or not a 32-byte key.

    The message names the file and the problem, never the key.
    """


class LinkError(AgriError, ConnectionError):
    """The MAVLink connection could not be opened or was lost."""


class CommandRefusedError(AgriError, RuntimeError):
    """The autopilot answered a command with a result other than ACCEPTED."""


class CommandTimeoutError(AgriError, TimeoutError):
    """No COMMAND_ACK (or confirming HEARTBEAT) arrived in time."""


class FenceError(AgriError, ValueError):
    """A geofence cannot be made or would stop the drone on its own plan."""

"""Exceptions of the recorder cores (the rest of agri_bringup has its own errors module)."""

from agri_common.errors import AgriError


class RecorderError(AgriError, RuntimeError):
    """The bag cannot be created or written (existing path, unknown topic, closed bag)."""


class MessageDefinitionError(AgriError, LookupError):
    """No message definition was found for a type; the message names the type and where it looked."""

"""Exceptions of the fleet bring-up (launcher, mission watcher, demo)."""

from agri_common.errors import AgriError


class FleetConfigError(AgriError, ValueError):
    """A fleet option, parameter file, fleet file or field file is unusable.

    The message names the file (when there is one) and the problem.
    """


class MissionConfigError(AgriError, ValueError):
    """A mission watcher setting is out of range (n_drones < 1, timeout <= 0, ...)."""

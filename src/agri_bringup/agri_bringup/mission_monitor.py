"""Fleet mission watcher core (ROS-free): the drones' mission statuses in, the
fleet's progress, the end of the mission and dead controllers out.

A drone's controller publishes ``/drone_<i>/mission_status`` (phase from the
reference, progress %) at a steady rate. A controller that has been heard and
then stays silent for ``status_timeout_s`` of wall time *and* of sim time is
*dead* (both: a slow, overloaded run advances sim time slowly, and a
stalled sim advances none, so neither alone proves a death): its drone is
reported once and excluded from the completion rule (in lockstep the simulator
drops it after ``lockstep_drone_timeout_s`` and the drone holds). A dead
controller that is heard again is live again, and is reported once as *back*
(an overloaded machine can stall every controller for longer than the timeout:
the real-time MAVLink fleet at load 8-12 did at its start). The mission is
*complete* when every live drone is LANDED and at least one drone landed.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

from agri_bringup.errors import MissionConfigError
from agri_common.types import Phase


class Outcome(enum.Enum):
    """How a run ended (or that it is still going)."""

    RUNNING = "running"
    COMPLETE = "complete"
    """every drone landed"""
    COMPLETE_WITH_LOSSES = "complete_with_losses"
    """every live drone landed; some controllers died"""


@dataclass(frozen=True)
class MonitorConfig:
    """Watcher settings; times are wall-clock seconds."""

    n_drones: int = 5
    status_timeout_s: float = 3.0
    """silence (wall s and sim s) after which a heard controller is dead"""

    def __post_init__(self) -> None:
        if self.n_drones < 1:
            raise MissionConfigError(f"n_drones must be >= 1, got {self.n_drones}")
        if not self.status_timeout_s > 0.0:
            raise MissionConfigError(f"status_timeout_s must be > 0, got {self.status_timeout_s}")


@dataclass(frozen=True)
class DroneView:
    """The last status of one drone as the watcher saw it."""

    drone_id: int
    phase: Phase | None = None
    progress_pct: float = 0.0
    detail: str = ""
    last_seen_s: float | None = None
    last_seen_sim_s: float = 0.0
    dead: bool = False


@dataclass(frozen=True)
class FleetReport:
    """The fleet at one instant."""

    drones: tuple[DroneView, ...]
    outcome: Outcome
    newly_dead: tuple[int, ...] = ()
    newly_back: tuple[tuple[int, float], ...] = ()
    """(drone id, wall s it was silent) of each dead controller heard again since the last report"""

    @property
    def progress_pct(self) -> float:
        """Mean progress over the drones (dead ones count with their last value)."""
        return sum(d.progress_pct for d in self.drones) / len(self.drones)

    @property
    def dead(self) -> tuple[int, ...]:
        """Ids of the drones whose controller died."""
        return tuple(d.drone_id for d in self.drones if d.dead)

    def line(self, sim_time_s: float | None = None, label: str = "sim") -> str:
        """One human-readable progress line."""
        counts: dict[str, int] = {}
        for d in self.drones:
            key = "DEAD" if d.dead else ("-" if d.phase is None else d.phase.name)
            counts[key] = counts.get(key, 0) + 1
        phases = " ".join(f"{k}x{v}" for k, v in sorted(counts.items()))
        t = "" if sim_time_s is None else f" | {label} {sim_time_s:7.1f} s"
        return f"progress {self.progress_pct:5.1f} % | {phases}{t}"


@dataclass
class FleetMonitor:
    """Accumulates statuses; :meth:`report` gives the fleet's state at a wall time."""

    config: MonitorConfig
    _views: list[DroneView] = field(default_factory=list)
    _back: list[tuple[int, float]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._views = [DroneView(i) for i in range(self.config.n_drones)]

    def on_status(self, drone_id: int, phase: int, progress_pct: float, detail: str, wall_s: float,
                  *, sim_s: float = 0.0) -> bool:
        """Record one status received at ``wall_s`` / ``sim_s``; False (ignored) for an unknown drone or phase."""
        if not 0 <= drone_id < self.config.n_drones:
            return False
        try:
            ph = Phase(phase)
        except ValueError:
            return False
        prev = self._views[drone_id]
        if prev.dead and prev.last_seen_s is not None:
            self._back.append((drone_id, wall_s - prev.last_seen_s))
        self._views[drone_id] = DroneView(drone_id, ph, float(progress_pct), detail, wall_s, sim_s, dead=False)
        return True

    def report(self, wall_s: float, sim_s: float | None = None) -> FleetReport:
        """Mark silent controllers dead and classify the run (``sim_s`` None: wall time only)."""
        newly: list[int] = []
        limit = self.config.status_timeout_s
        for i, v in enumerate(self._views):
            silent = v.last_seen_s is not None and wall_s - v.last_seen_s > limit
            if sim_s is not None:
                silent = silent and sim_s - v.last_seen_sim_s > limit
            if silent and not v.dead:
                self._views[i] = DroneView(i, v.phase, v.progress_pct, "no mission status", v.last_seen_s,
                                           v.last_seen_sim_s, dead=True)
                newly.append(i)
        views = tuple(self._views)
        live = [v for v in views if not v.dead]
        landed = [v for v in live if v.phase is Phase.LANDED]
        if live and len(landed) == len(live):
            outcome = Outcome.COMPLETE if len(live) == len(views) else Outcome.COMPLETE_WITH_LOSSES
        else:
            outcome = Outcome.RUNNING
        back, self._back = tuple(self._back), []
        return FleetReport(views, outcome, tuple(newly), back)

"""The fleet start barrier (ROS-free; mission_node's ``start_barrier`` for the MAVLink backends).

Each drone's bridge reports *ready* once it is at its take-off height. The fleet starts once:
when every drone is ready, or, ``timeout_s`` after the first drone was, with the ready ones
(the others then fly on their own late clocks). Times are monotonic wall seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

from agri_bringup.errors import MissionConfigError


@dataclass(frozen=True)
class BarrierOpen:
    """The fleet starts now: the drones not ready (empty when all are) and how long the first waited (s)."""

    missing: tuple[int, ...]
    waited_s: float


class StartBarrier:
    """One start for ``n_drones`` drones (see the module doc)."""

    def __init__(self, n_drones: int, timeout_s: float) -> None:
        if n_drones < 1 or not timeout_s > 0.0:
            raise MissionConfigError(f"start barrier needs n_drones >= 1 and start_barrier_timeout_s > 0, got "
                                     f"{n_drones}, {timeout_s}")
        self.n_drones = n_drones
        self.timeout_s = timeout_s
        self.ready_since_s: dict[int, float] = {}
        """Drone -> when it first reported ready."""
        self.opened = False

    def mark_ready(self, drone_id: int, now_s: float) -> bool:
        """Drone ``drone_id`` is ready; True the first time it says so."""
        if drone_id in self.ready_since_s:
            return False
        self.ready_since_s[drone_id] = now_s
        return True

    def check(self, now_s: float) -> BarrierOpen | None:
        """Open the barrier if it is due (once); None while it waits or after it opened."""
        if self.opened or not self.ready_since_s:
            return None
        waited_s = now_s - min(self.ready_since_s.values())
        missing = tuple(sorted(set(range(self.n_drones)) - set(self.ready_since_s)))
        if missing and waited_s < self.timeout_s:
            return None
        self.opened = True
        return BarrierOpen(missing, waited_s)

"""Command bookkeeping of ``sim_node``, without ROS: the lockstep gate and the
real-time watchdog. Times are wall-clock seconds given by the caller.

Lockstep (ARCHITECTURE "Lockstep protocol"): :class:`LockstepGate` collects the
step-``k`` command of every drone; the sim advances when each drone has one or
is *lost*. A drone is declared lost when (a) ``drone_timeout_s`` > 0, (b) it has
answered at least once before, (c) at least one other drone has already
answered step ``k``, and (d) ``drone_timeout_s`` of wall time has passed since
state ``k`` was first published. (b) and (c) keep the sim waiting while the
whole fleet waits for its plan at step 0, or when every controller is silent.
A lost drone holds (hover in place, spray off). It *rejoins* as soon as a
command for the current step arrives from it; that command is used.

Real-time: :class:`RealtimeWatchdog` holds a drone whose latest command is older
than ``command_timeout_s``, and reports each start and end of such a hold once. A
drone that never sent a command holds too (an airborne start must not fall while
its controller starts); it is reported once its silence exceeds the timeout.

Pace (``max_real_time_factor``): :class:`Pacer` spaces lockstep steps so that the
sim runs at most that many times faster than the wall clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from agri_common.types import BoolArray, FloatArray
from agri_sim.dynamics import NC
from agri_sim.errors import SimConfigError


class Offer(Enum):
    """What became of an offered command."""

    ACCEPTED = "accepted"
    REJOINED = "rejoined"
    DUPLICATE = "duplicate"
    STALE = "stale"
    FUTURE = "future"
    UNKNOWN_DRONE = "unknown_drone"
    NON_FINITE = "non_finite"


@dataclass
class CommandRow:
    """One command as the plant takes it (SI, body FLU)."""

    collective_thrust_n: float
    moment_x_nm: float
    moment_y_nm: float
    moment_z_nm: float
    spray: bool
    hold: bool

    def finite(self) -> bool:
        """All numbers finite."""
        isfinite = math.isfinite
        return (isfinite(self.collective_thrust_n) and isfinite(self.moment_x_nm) and isfinite(self.moment_y_nm)
                and isfinite(self.moment_z_nm))

    def store(self, cmd: FloatArray, hold_req: BoolArray, drone_id: int) -> None:
        """Write this command into row ``drone_id`` of (n, NC) ``cmd`` and of ``hold_req``."""
        c = cmd[drone_id]
        c[0], c[1], c[2], c[3] = self.collective_thrust_n, self.moment_x_nm, self.moment_y_nm, self.moment_z_nm
        c[4] = 1.0 if self.spray else 0.0
        hold_req[drone_id] = self.hold


class LockstepGate:
    """Collects step-k commands of n drones (see module doc)."""

    def __init__(self, n_drones: int, drone_timeout_s: float) -> None:
        if not (math.isfinite(drone_timeout_s) and drone_timeout_s >= 0.0):
            raise SimConfigError(f"lockstep_drone_timeout_s={drone_timeout_s!r} must be >= 0 (0 disables)")
        self.n = n_drones
        self.drone_timeout_s = drone_timeout_s
        self.cmd: FloatArray = np.zeros((n_drones, NC))
        self.hold_req: BoolArray = np.zeros(n_drones, dtype=np.bool_)
        self.have: BoolArray = np.zeros(n_drones, dtype=np.bool_)
        self.lost: BoolArray = np.zeros(n_drones, dtype=np.bool_)
        self.seen: BoolArray = np.zeros(n_drones, dtype=np.bool_)
        self.step = 0
        self._step_start_s = 0.0
        self._count = 0

    def begin(self, step: int, now_s: float) -> None:
        """State ``step`` has just been published for the first time."""
        self.step = step
        self._step_start_s = now_s
        self.have[:] = False
        self.hold_req[:] = False
        self._count = 0

    def offer(self, drone_id: int, step: int, row: CommandRow) -> Offer:
        """Offer a command; only a finite command of a known drone for the current step is kept."""
        if not 0 <= drone_id < self.n:
            return Offer.UNKNOWN_DRONE
        if not row.finite():
            return Offer.NON_FINITE
        if step < self.step:
            return Offer.STALE
        if step > self.step:
            return Offer.FUTURE
        if self.have[drone_id]:
            return Offer.DUPLICATE
        row.store(self.cmd, self.hold_req, drone_id)
        self.have[drone_id] = True
        self.seen[drone_id] = True
        self._count += 1
        if self.lost[drone_id]:
            self.lost[drone_id] = False
            return Offer.REJOINED
        return Offer.ACCEPTED

    def check_lost(self, now_s: float) -> list[int]:
        """Declare lost the drones that qualify now; returns the newly lost ids."""
        if self.drone_timeout_s <= 0.0 or self._count == 0 or now_s - self._step_start_s < self.drone_timeout_s:
            return []
        newly = self.seen & ~self.have & ~self.lost
        ids = np.flatnonzero(newly).tolist()
        self.lost[newly] = True
        return [int(i) for i in ids]

    def ready(self) -> bool:
        """Every drone has its step-k command or is lost."""
        return self._count + int(np.count_nonzero(self.lost & ~self.have)) >= self.n

    def hold_mask(self) -> BoolArray:
        """(n,) drones to hold this step: hold requested or lost without a command."""
        mask: BoolArray = self.hold_req | (self.lost & ~self.have)
        return mask


class RealtimeWatchdog:
    """Latest command of each drone and the command timeout (see module doc)."""

    def __init__(self, n_drones: int, command_timeout_s: float, start_s: float) -> None:
        if not (math.isfinite(command_timeout_s) and command_timeout_s > 0.0):
            raise SimConfigError(f"command_timeout_s={command_timeout_s!r} must be > 0")
        self.n = n_drones
        self.timeout_s = command_timeout_s
        self.cmd: FloatArray = np.zeros((n_drones, NC))
        self.hold_req: BoolArray = np.zeros(n_drones, dtype=np.bool_)
        self.last_s: FloatArray = np.full(n_drones, start_s)
        self.timed_out: BoolArray = np.zeros(n_drones, dtype=np.bool_)
        self.ever: BoolArray = np.zeros(n_drones, dtype=np.bool_)

    def offer(self, drone_id: int, row: CommandRow, now_s: float) -> Offer:
        """Keep the latest finite command of a known drone."""
        if not 0 <= drone_id < self.n:
            return Offer.UNKNOWN_DRONE
        if not row.finite():
            return Offer.NON_FINITE
        row.store(self.cmd, self.hold_req, drone_id)
        self.last_s[drone_id] = now_s
        self.ever[drone_id] = True
        return Offer.ACCEPTED

    def update(self, now_s: float) -> tuple[list[int], list[int]]:
        """Refresh the timeouts; returns (ids that started holding, ids that resumed)."""
        expired = (now_s - self.last_s) > self.timeout_s
        started = np.flatnonzero(expired & ~self.timed_out).tolist()
        resumed = np.flatnonzero(~expired & self.timed_out).tolist()
        self.timed_out[:] = expired
        return [int(i) for i in started], [int(i) for i in resumed]

    def hold_mask(self) -> BoolArray:
        """(n,) drones to hold this step."""
        mask: BoolArray = self.hold_req | self.timed_out | ~self.ever
        return mask


class Pacer:
    """Holds a lockstep sim to at most ``max_rtf`` sim seconds per wall second.

    :meth:`wait_s` says how long (wall s) to wait before the next step of ``step_s`` sim
    seconds; :meth:`stepped` books a step taken at ``now_s``. The steps are spaced by
    ``step_s / max_rtf`` of wall time on average: a step that comes late (the controllers
    were slow) lets the next ones catch up by at most one spacing, so a stall is never
    followed by a burst. ``max_rtf`` 0: no limit (every wait is 0).
    """

    def __init__(self, max_rtf: float, step_s: float) -> None:
        if max_rtf < 0.0 or step_s <= 0.0:
            raise SimConfigError(f"Pacer needs max_rtf >= 0 and step_s > 0, got {max_rtf!r}, {step_s!r}")
        self.spacing_s = step_s / max_rtf if max_rtf > 0.0 else 0.0
        self._due_s: float | None = None

    def wait_s(self, now_s: float) -> float:
        """Wall seconds until the next step is due (0 when it is due now)."""
        return 0.0 if self._due_s is None else max(self._due_s - now_s, 0.0)

    def stepped(self, now_s: float) -> None:
        """Book a step taken at ``now_s`` (wall s)."""
        if self.spacing_s <= 0.0:
            return
        if self._due_s is None:
            self._due_s = now_s + self.spacing_s
        else:  # late by more than a spacing: the next step is due at once, then the spacing again
            self._due_s = max(self._due_s + self.spacing_s, now_s)

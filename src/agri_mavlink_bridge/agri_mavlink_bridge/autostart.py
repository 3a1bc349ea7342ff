"""Automatic mission start of one bridge (``auto_start``): GUIDED, arm, take off, fly the reference, land.

For simulated fleets (``./agri fleet --backend mavlink-sim``), where no operator calls the bridge's
services. A real aircraft is armed by its operator: the option is off by default.

Sequence, one step per setpoint tick, never blocking (commands are sent and their COMMAND_ACKs
read on later ticks, so the setpoint stream and the failsafes keep running):

1. WAIT until the bridge holds a reference and the vehicle reports a position (EKF ready);
2. GUIDED: MAV_CMD_DO_SET_MODE every ``retry_s`` until the HEARTBEAT shows the guided mode;
3. ARM: MAV_CMD_COMPONENT_ARM_DISARM every ``arm_retry_s`` while refused (pre-arm checks);
4. TAKEOFF: MAV_CMD_NAV_TAKEOFF to the height of the reference's first sample after TAKEOFF
   (above its first sample, the home), until ACCEPTED (back to ARM if the vehicle disarmed);
5. CLIMB until within ``climb_tolerance_m`` of that height; then the reference clock starts so
   that its first post-take-off sample is *now* (position targets before this would cut the
   autopilot's own take-off short). A climb that stalls below it (no ``climb_stall_m`` of height
   gained for ``climb_stall_s``: the take-off was cut short, say by a hold target) starts the
   reference anyway, with a warning: its position targets then bring the vehicle up;
   With a fleet start (``wait_for_fleet_start``) it goes to READY instead: it hovers at the
   take-off height (the autopilot holds the NAV_TAKEOFF target) until :meth:`AutoStart.set_fleet_start`
   gives the one start time of the whole fleet, and then the first post-take-off sample is at that
   time for every drone, so the formation's separation (planned on one clock) holds in the air. A
   drone ready more than ``LATE_TOLERANCE_S`` after the fleet start has missed it: MISSED, it lands
   where it is (MAV_CMD_NAV_LAND until ACCEPTED) and never flies the reference, with an error;
6. FLYING: the bridge streams the reference; when it reaches its LANDING phase (or its end),
   MAV_CMD_NAV_LAND, repeated until ACCEPTED; DONE once the vehicle has disarmed.
"""

from __future__ import annotations

import logging
import math
from enum import Enum

import numpy as np

from agri_common.fleet_clock import FleetClock
from agri_common.trajectory import Trajectory
from agri_common.types import Phase
from agri_mavlink_bridge.setpoints import CommandLong
from agri_mavlink_bridge.telemetry import VehicleSnapshot

LOG = logging.getLogger("agri_mavlink_bridge.autostart")
MAV_RESULT_ACCEPTED = 0
CMD_DO_SET_MODE = 176
CMD_ARM_DISARM = 400
CMD_NAV_TAKEOFF = 22
CMD_NAV_LAND = 21


class Stage(Enum):
    """Where the automatic start is."""

    WAIT = "wait"
    GUIDED = "guided"
    ARM = "arm"
    TAKEOFF = "takeoff"
    CLIMB = "climb"
    READY = "ready"
    FLYING = "flying"
    LANDING = "landing"
    DONE = "done"
    MISSED = "missed the fleet start: landing here"


def takeoff_plan(traj: Trajectory) -> tuple[float, float]:
    """(time of the first sample after TAKEOFF (s), its height above the first sample (m))."""
    after = np.flatnonzero(traj.phase != int(Phase.TAKEOFF))
    k = int(after[0]) if after.size else 0
    return float(traj.t_s[k]), float(traj.position_m[k, 2] - traj.position_m[0, 2])


LATE_TOLERANCE_S = 0.5
"""A drone ready this long after the fleet start has missed it (below: a tick's jitter, it is on time)."""


def due_start_s(fleet_start_s: float, now_s: float) -> float | None:
    """For a drone ready at ``now_s``: the fleet start once it has come, None while it is unknown
    (NaN) or ahead, and None for a drone that missed it (:func:`missed_start_s`)."""
    if math.isnan(fleet_start_s) or now_s < fleet_start_s or now_s - fleet_start_s > LATE_TOLERANCE_S:
        return None
    return fleet_start_s


def missed_start_s(fleet_start_s: float, now_s: float) -> float:
    """How late (s) a drone ready at ``now_s`` is for the fleet start, when more than ``LATE_TOLERANCE_S``
    (NaN otherwise). Such a drone never flies the reference: on its own, late clock it would fly the
    others' planned paths up to that lateness behind them (the turns are flown in trail, 6 m apart)."""
    if math.isnan(fleet_start_s) or now_s - fleet_start_s <= LATE_TOLERANCE_S:
        return math.nan
    return now_s - fleet_start_s


def landing_time_s(traj: Trajectory) -> float:
    """Reference time at which the LANDING phase starts (its end if it has none)."""
    landing = np.flatnonzero(traj.phase == int(Phase.LANDING))
    return float(traj.t_s[int(landing[0])]) if landing.size else float(traj.t_s[-1])


class AutoStart:
    """The automatic start's state machine (times in monotonic s)."""

    def __init__(self, set_mode: CommandLong, *, retry_s: float = 1.0, arm_retry_s: float = 2.0,
                 climb_tolerance_m: float = 0.3, climb_stall_s: float = 5.0, climb_stall_m: float = 0.1,
                 wait_for_fleet_start: bool = False) -> None:
        self.set_mode_cmd = set_mode
        self.wait_for_fleet_start = wait_for_fleet_start
        self.fleet_start_s = math.nan
        """Monotonic time the fleet's first post-take-off samples are due (NaN until given)."""
        self.retry_s = retry_s
        self.arm_retry_s = arm_retry_s
        self.climb_tolerance_m = climb_tolerance_m
        self.climb_stall_s = climb_stall_s
        self.climb_stall_m = climb_stall_m
        self._climb_best = (-math.inf, math.nan)
        """(highest height of the climb so far (m), monotonic time it was reached (s))."""
        self.stage = Stage.WAIT
        self.flight_start_s = math.nan
        """Monotonic time of the reference's t = 0 once FLYING (NaN before)."""
        self._next_s = -math.inf
        self._was_armed = False
        self.fleet_clock = FleetClock()
        """The fleet's hold history (the bridge's clock): the landing is due at the reference's LANDING
        phase on that clock, not on the plan's (a fleet hold delays it by the hold)."""

    def set_fleet_start(self, start_s: float) -> None:
        """The fleet's start (monotonic s): the first post-take-off sample of every drone is due then."""
        self.fleet_start_s = float(start_s)

    @property
    def ready(self) -> bool:
        """At the take-off height, waiting for the fleet start (or already flying)."""
        return self.stage in (Stage.READY, Stage.FLYING, Stage.LANDING, Stage.DONE)

    @property
    def streaming(self) -> bool:
        """The reference may be streamed (FLYING or landing)."""
        return self.stage in (Stage.FLYING, Stage.LANDING, Stage.DONE)

    def _due(self, now_s: float, period_s: float) -> bool:
        if now_s < self._next_s:
            return False
        self._next_s = now_s + period_s
        return True

    def _go(self, stage: Stage) -> None:
        LOG.info("auto start: %s -> %s", self.stage.value, stage.value)
        self.stage = stage
        self._next_s = -math.inf
        self._climb_best = (-math.inf, math.nan)

    def step(self, now_s: float, snap: VehicleSnapshot, guided_mode: str, traj: Trajectory | None,
             acks: dict[int, int]) -> CommandLong | None:
        """Advance; returns the command to send now (or None). Reads and removes its ACKs from ``acks``."""
        if traj is None:
            return None
        t_first, height = takeoff_plan(traj)
        if self.stage is Stage.WAIT and snap.have_position and snap.heartbeat_count > 0:
            self._go(Stage.GUIDED)
        if self.stage is Stage.GUIDED:
            acks.pop(CMD_DO_SET_MODE, None)
            if snap.mode == guided_mode:
                self._go(Stage.ARM)
            elif self._due(now_s, self.retry_s):
                return self.set_mode_cmd
        if self.stage is Stage.ARM:
            acks.pop(CMD_ARM_DISARM, None)
            if snap.armed:
                self._go(Stage.TAKEOFF)
            elif self._due(now_s, self.arm_retry_s):
                return CommandLong(CMD_ARM_DISARM, (1.0, 0, 0, 0, 0, 0, 0))
        if self.stage is Stage.TAKEOFF:
            if acks.pop(CMD_NAV_TAKEOFF, None) == MAV_RESULT_ACCEPTED:
                self._go(Stage.CLIMB)
            elif not snap.armed:
                self._go(Stage.ARM)
            elif self._due(now_s, self.retry_s):
                return CommandLong(CMD_NAV_TAKEOFF, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, height))
        if self.stage is Stage.CLIMB:
            climbed = float(snap.position_m[2] - traj.position_m[0, 2])
            if climbed > self._climb_best[0] + self.climb_stall_m or math.isnan(self._climb_best[1]):
                self._climb_best = (climbed, now_s)
            stalled = now_s - self._climb_best[1] >= self.climb_stall_s
            if climbed >= height - self.climb_tolerance_m or (stalled and snap.armed):
                if stalled and climbed < height - self.climb_tolerance_m:
                    LOG.warning("auto start: the climb stalled at %.2f m of %.2f m for %.1f s: flying the reference "
                                "from here", climbed, height, self.climb_stall_s)
                if self.wait_for_fleet_start:
                    self._go(Stage.READY)
                else:
                    self.flight_start_s = now_s - t_first
                    self._go(Stage.FLYING)
            elif not snap.armed:
                self._go(Stage.ARM)
        if self.stage is Stage.READY and (start := due_start_s(self.fleet_start_s, now_s)) is not None:
            self.flight_start_s = start - t_first
            self._go(Stage.FLYING)
        if self.stage is Stage.READY and not math.isnan(late_s := missed_start_s(self.fleet_start_s, now_s)):
            LOG.error("auto start: ready %.1f s after the fleet start: landing here instead of flying the reference "
                      "late (its separation to the others would not hold)", late_s)
            self._go(Stage.MISSED)
        if (self.stage is Stage.MISSED and acks.get(CMD_NAV_LAND) != MAV_RESULT_ACCEPTED
                and self._due(now_s, self.retry_s)):
            acks.pop(CMD_NAV_LAND, None)
            return CommandLong(CMD_NAV_LAND, (0.0, 0, 0, 0, 0, 0, 0))
        if self.stage is Stage.FLYING and (
                self.fleet_clock.reference_time_s(now_s, self.flight_start_s) >= landing_time_s(traj)):
            self._go(Stage.LANDING)
        if self.stage is Stage.LANDING:
            self._was_armed = self._was_armed or snap.armed
            if acks.get(CMD_NAV_LAND) == MAV_RESULT_ACCEPTED and not snap.armed:
                self._go(Stage.DONE)
            elif acks.get(CMD_NAV_LAND) != MAV_RESULT_ACCEPTED and self._due(now_s, self.retry_s):
                acks.pop(CMD_NAV_LAND, None)
                return CommandLong(CMD_NAV_LAND, (0.0, 0, 0, 0, 0, 0, 0))
        return None

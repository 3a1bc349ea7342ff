"""The fleet start of a bridge without ``auto_start`` (real aircraft, flown up by their operator).

With ``wait_for_fleet_start`` the bridge streams no reference setpoint until the fleet starts, so
that neither an operator's take-off nor a late arm gets targets from the middle of the reference:

1. the operator arms, switches to the guided mode and takes off (the bridge's services or an RC);
2. the bridge reports *ready* (``/drone_<i>/ready``) once the vehicle is armed, in the guided mode
   and within ``climb_tolerance_m`` of the reference's take-off height above its first sample;
3. ``mission_node``'s start barrier publishes one ``/fleet/start`` when every drone is ready;
4. at that instant the bridge starts the reference at its first post-take-off sample, as every
   other drone does: the formation's plan holds on one clock. A drone ready more than
   ``LATE_TOLERANCE_S`` after the fleet start has missed it: it never flies the reference (on its
   own, late clock it would fly the others' paths behind them) and keeps hovering, with an error
   for its operator to land it.

Ready means armed, in the guided mode, at the take-off height *and placed on the field*: a vehicle
whose frame is not known yet (no GPS_GLOBAL_ORIGIN) has no position in the field frame.

Readiness is sticky: a drone that dips below the height after reporting ready stays ready (the
streamed reference brings it back up).
"""

from __future__ import annotations

import logging
import math

from agri_common.trajectory import Trajectory
from agri_mavlink_bridge.autostart import due_start_s, missed_start_s, takeoff_plan
from agri_mavlink_bridge.telemetry import VehicleSnapshot

LOG = logging.getLogger("agri_mavlink_bridge.fleet_start")


class FleetStartGate:
    """Holds the reference back until the fleet start (times in monotonic s)."""

    def __init__(self, climb_tolerance_m: float = 0.3) -> None:
        self.climb_tolerance_m = climb_tolerance_m
        self.fleet_start_s = math.nan
        self.flight_start_s = math.nan
        """Monotonic time of the reference's t = 0 once started (NaN before)."""
        self.ready = False
        self.missed = False
        """Ready too late for the fleet start: the reference is never streamed."""

    @property
    def streaming(self) -> bool:
        """The reference may be streamed."""
        return not math.isnan(self.flight_start_s)

    def set_fleet_start(self, start_s: float) -> None:
        """The fleet's start (monotonic s)."""
        self.fleet_start_s = float(start_s)

    def step(self, now_s: float, snap: VehicleSnapshot, guided_mode: str, traj: Trajectory | None) -> None:
        """Update readiness and start the reference when due."""
        if traj is None or self.streaming or self.missed:
            return
        t_first, height = takeoff_plan(traj)
        climbed = float(snap.position_m[2] - traj.position_m[0, 2])
        if (not self.ready and snap.have_position and snap.armed and snap.mode == guided_mode
                and climbed >= height - self.climb_tolerance_m):
            self.ready = True
            LOG.info("ready: armed, %s, %.2f m up (take-off height %.2f m)", guided_mode, climbed, height)
        if self.ready and (start := due_start_s(self.fleet_start_s, now_s)) is not None:
            self.flight_start_s = start - t_first
        elif self.ready and not math.isnan(late_s := missed_start_s(self.fleet_start_s, now_s)):
            self.missed = True
            LOG.error("ready %.1f s after the fleet start: not flying the reference (late, its separation to the "
                      "others would not hold); hovering here: land it", late_s)

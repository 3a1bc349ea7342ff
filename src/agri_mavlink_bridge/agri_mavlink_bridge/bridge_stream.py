"""The bridge's setpoint stream: the reference's target, the hold, the spray valve, an unreachable vehicle
(a mixin of :class:`agri_mavlink_bridge.bridge.Bridge`, which decides in ``tick`` which one goes out)."""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import Any

from agri_common.fleet_clock import FleetClock
from agri_common.trajectory import Trajectory
from agri_mavlink_bridge.autostart import AutoStart
from agri_mavlink_bridge.config import Autopilot, BridgeConfig, SetpointMode
from agri_mavlink_bridge.failsafe import Failsafe
from agri_mavlink_bridge.fleet_start import FleetStartGate
from agri_mavlink_bridge.latency import LatencyEstimator, setpoint_lead_s
from agri_mavlink_bridge.link import MavLink
from agri_mavlink_bridge.rejoin import REJOIN_RADIUS_M, distance_to_reference_m
from agri_mavlink_bridge.services import MAV_RESULT_ACCEPTED, MAV_RESULT_NAMES
from agri_mavlink_bridge.setpoints import Setpoint, attitude_target, hold_target, position_target, spray_command
from agri_mavlink_bridge.telemetry import TelemetryTracker, VehicleSnapshot

LOG = logging.getLogger("agri_mavlink_bridge.bridge")
SPRAY_REFRESH_S = 1.0
"""The spray valve's state is sent again this often (s), in case a COMMAND_LONG was lost."""
PARAM_RETRY_S = 2.0
"""An unanswered PARAM_REQUEST_READ is sent again after this long (s)."""
GUID_OPTIONS_THRUST_AS_THRUST = 8
"""ArduCopter GUID_OPTIONS bit 3: SET_ATTITUDE_TARGET's thrust is a thrust, not a climb rate."""


class BridgeStream:
    """Setpoints and spray; the bridge provides the attributes declared here."""

    config: BridgeConfig
    link: MavLink
    failsafe: Failsafe
    telemetry: TelemetryTracker
    latency: LatencyEstimator
    counters: Any
    autostart: AutoStart | None
    start_gate: FleetStartGate | None
    last_setpoint: Setpoint | None
    on_setpoint: Callable[[Setpoint], None] | None
    _fleet_clock: FleetClock
    _reference: Trajectory | None
    _hold: Setpoint | None
    _spray_sent: bool | None
    _spray_sent_s: float
    _opened_s: float
    _warned_unreachable: bool
    _joined: bool
    _prestream_hold: Setpoint | None
    _guid_options: int | None
    """ArduCopter's GUID_OPTIONS as the vehicle reported it (None until then)."""
    _param_request_due_s: float
    _warned_guid_options: bool
    """PX4: the hold streamed while the reference is held back (:meth:`_offboard_prestream`)."""
    _acks: dict[int, int]
    _valve_refused: bool
    """The vehicle's latest COMMAND_ACK to the valve command was not ACCEPTED: the valve is not where the
    bridge put it, and the spray is reported off."""
    """Uncoordinated start: the vehicle has been within REJOIN_RADIUS_M of its reference's current point."""

    def snapshot(self) -> VehicleSnapshot:
        raise NotImplementedError

    def _flight_start_s(self) -> float:
        raise NotImplementedError

    def _reference_now(self, now_s: float) -> tuple[Trajectory, float] | None:
        raise NotImplementedError

    def _distance_to_reference(self, now_s: float) -> float:
        ref = self._reference_now(now_s)
        return math.nan if ref is None else distance_to_reference_m(ref[0], ref[1], self.snapshot().position_m)

    def _must_join_first(self, now_s: float) -> bool:
        """Without an automatic or a fleet start (one node, flown by its operator), the reference is streamed
        only once the vehicle is within :data:`REJOIN_RADIUS_M` of the reference's current point: a reference
        given to a vehicle that is elsewhere (airborne, or a re-published plan) would otherwise send it in a
        straight line to that point, from the ground up to the take-off's start. Until then it holds."""
        if (self._joined or self.autostart is not None or self.start_gate is not None
                or self.config.setpoint_mode is SetpointMode.ATTITUDE or self._reference_now(now_s) is None):
            return False
        d = self._distance_to_reference(now_s)
        if d <= REJOIN_RADIUS_M:
            self._joined = True
            LOG.info("on the reference (%.2f m from its current point): streaming it", d)
            return False
        if self._hold is None:
            LOG.warning("the reference's current point is %.1f m away: holding here until the vehicle is within "
                        "%.1f m of it (or start with auto_start / wait_for_fleet_start)", d, REJOIN_RADIUS_M)
        return True

    def _on_param_value(self, msg: Any) -> None:
        name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode("ascii", "replace")
        if name.rstrip("\x00") == "GUID_OPTIONS":
            self._guid_options = round(float(msg.param_value))

    def _attitude_thrust_ok(self, now_s: float) -> bool:
        """Whether the vehicle reads SET_ATTITUDE_TARGET's thrust as the bridge means it. ArduCopter reads it
        as a thrust only with GUID_OPTIONS bit 3 (8) set; by default (0) as a climb rate,
        (thrust - 0.5) * 2 * PILOT_SPEED_UP, so that any thrust off hover would climb or sink for as long
        as it is held. In attitude mode on ArduPilot GUID_OPTIONS is read (PARAM_REQUEST_READ, every
        :data:`PARAM_RETRY_S` until answered) and nothing is flown before it says bit 3."""
        if self.config.setpoint_mode is not SetpointMode.ATTITUDE or self.config.autopilot is Autopilot.PX4:
            return True
        if self._guid_options is None:
            if now_s >= self._param_request_due_s and self.failsafe.heartbeat_fresh(now_s):
                self.link.request_param("GUID_OPTIONS")
                self._param_request_due_s = now_s + PARAM_RETRY_S
            return False
        ok = bool(self._guid_options & GUID_OPTIONS_THRUST_AS_THRUST)
        if not ok and not self._warned_guid_options:
            LOG.error("GUID_OPTIONS=%d lacks bit 3 (8, SetAttitudeTarget interprets thrust as thrust): ArduCopter "
                      "would take the attitude targets' thrust as a climb rate. Nothing is flown in attitude mode; "
                      "set GUID_OPTIONS to %d", self._guid_options, self._guid_options | GUID_OPTIONS_THRUST_AS_THRUST)
            self._warned_guid_options = True
        return ok

    def _offboard_prestream(self) -> Setpoint | None:
        """PX4 enters OFFBOARD only with a setpoint stream already flowing (>= 2 Hz), and leaves it when the
        stream stops. While the reference is held back (the take-off, the wait for the fleet start), a hold
        goes out at the vehicle's position, following it until the vehicle is in OFFBOARD and fixed from
        then on: the operator (or the automatic start) can switch, and the vehicle holds where it was.
        None on ArduPilot, whose GUIDED needs no stream first, or without a position."""
        if self.config.autopilot is not Autopilot.PX4 or self.config.setpoint_mode is SetpointMode.ATTITUDE:
            return None
        snap = self.snapshot()
        if not snap.have_position:
            return None
        if snap.mode != "OFFBOARD" or self._prestream_hold is None:
            self._prestream_hold = hold_target(snap.position_m, float(snap.attitude_rad[2]),
                                               self.telemetry.frame.offset_enu_m)
        return self._prestream_hold

    def _vehicle_accepts_setpoints(self) -> bool:
        """ArduPilot takes targets only in GUIDED / GUIDED_NOGPS; PX4 needs the stream before OFFBOARD."""
        if self.config.autopilot is Autopilot.PX4:
            return True
        return self.snapshot().mode in ("GUIDED", "GUIDED_NOGPS")

    def _check_unreachable(self, now_s: float) -> None:
        waited = min(now_s - self._opened_s, self.failsafe.link_down_for_s(now_s))
        if waited > self.config.connect_timeout_s:
            if not self._warned_unreachable:
                LOG.error("no HEARTBEAT from system %d on %s for %.1f s: vehicle unreachable, reopening with backoff",
                          self.config.target_system, self.config.connection_url, waited)
                self._warned_unreachable = True
            self.link.reopen(now_s)
            self._opened_s = math.nan

    def _hold_setpoint(self) -> Setpoint | None:
        if self._hold is None:
            snap = self.snapshot()
            if not snap.have_position:
                return None
            self._hold = hold_target(snap.position_m, float(snap.attitude_rad[2]), self.telemetry.frame.offset_enu_m)
        return self._hold

    def _active_setpoint(self, now_s: float) -> Setpoint | None:
        cmd = self.failsafe.command
        if self.config.setpoint_mode is SetpointMode.ATTITUDE:
            return attitude_target(cmd, self.config) if cmd is not None else None
        if self._reference is None or (self.autostart is not None and not self.autostart.streaming):
            return None
        if self.start_gate is not None and not self.start_gate.streaming:
            return None
        start = self._flight_start_s()
        t = now_s + setpoint_lead_s(self.config.setpoint_lead_s, self.latency)
        clock = self._fleet_clock
        return position_target(clock.warp(self._reference.sample(clock.reference_time_s(t, start)), t),
                               self.telemetry.frame.offset_enu_m)

    def _send_setpoint(self, sp: Setpoint) -> None:
        self.link.send_setpoint(sp)
        self.last_setpoint = sp
        self.counters.setpoints_sent += 1
        if self.on_setpoint is not None:
            self.on_setpoint(sp)

    def _update_spray(self, on: bool, now_s: float) -> None:
        cmd = spray_command(self.config, on)
        result = self._acks.pop(cmd.command, None)
        if result is not None:
            refused = result != MAV_RESULT_ACCEPTED
            if refused and not self._valve_refused:
                self.counters.nacks += 1
                LOG.error("the vehicle refused the spray valve command %d (%s): spray reported off. ArduPilot "
                          "refuses DO_SET_SERVO on a channel with a SERVOn_FUNCTION; PX4 does not take it from a "
                          "ground station", cmd.command, MAV_RESULT_NAMES.get(result, str(result)))
            elif not refused and self._valve_refused:
                LOG.info("the vehicle accepts the spray valve command again")
            self._valve_refused = refused
        if self._spray_sent is not on or now_s - self._spray_sent_s >= SPRAY_REFRESH_S:
            self.link.send_command(cmd)
            self._spray_sent, self._spray_sent_s = on, now_s

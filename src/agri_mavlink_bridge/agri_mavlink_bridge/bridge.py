"""The bridge core: one vehicle, ROS-free (the node only converts messages and wires timers).

Call :meth:`Bridge.poll` often (reads telemetry and ACKs), :meth:`Bridge.tick`
at ``setpoint_rate_hz`` (failsafe decision, setpoint stream, spray valve, GCS
HEARTBEAT, rate requests, reconnection), and the service methods
(:meth:`arm`, :meth:`set_mode`, ...), which send a COMMAND_LONG and keep polling
and ticking until its COMMAND_ACK or the timeout. All times are monotonic seconds.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from agri_common.fleet_clock import FleetClock
from agri_common.trajectory import Trajectory
from agri_common.types import ControlCommand, DroneStateCore
from agri_mavlink_bridge.autostart import AutoStart, Stage
from agri_mavlink_bridge.bridge_stream import BridgeStream
from agri_mavlink_bridge.config import BridgeConfig, SetpointMode
from agri_mavlink_bridge.failsafe import Failsafe, FailsafeDecision, HoldReason, LinkState
from agri_mavlink_bridge.fence import FenceItem
from agri_mavlink_bridge.fence_service import BridgeFence
from agri_mavlink_bridge.fence_upload import FenceUpload
from agri_mavlink_bridge.fleet_start import FleetStartGate
from agri_mavlink_bridge.latency import LatencyEstimator
from agri_mavlink_bridge.link import MAV_AUTOPILOT_INVALID, MAV_TYPE_GCS, MavLink
from agri_mavlink_bridge.modes import set_mode_params
from agri_mavlink_bridge.rejoin import MIN_REJOIN_LAG_S, rejoin_lag_s
from agri_mavlink_bridge.services import MAV_CMD_DO_SET_MODE
from agri_mavlink_bridge.setpoints import (
    CommandLong,
    Setpoint,
    brake_target,
    spray_command,
)
from agri_mavlink_bridge.signing import SigningKey
from agri_mavlink_bridge.telemetry import TelemetryTracker, VehicleSnapshot
from agri_mavlink_bridge.vehicle_frame import VehicleFrame

LOG = logging.getLogger("agri_mavlink_bridge.bridge")
STREAMS_HZ = (("LOCAL_POSITION_NED", 32, 1.0), ("ATTITUDE", 30, 1.0), ("GLOBAL_POSITION_INT", 33, 0.5),
              ("SYS_STATUS", 1, 0.04), ("BATTERY_STATUS", 147, 0.04))
"""(name, id, fraction of telemetry_rate_hz) requested after the first HEARTBEAT (50/50/25/2/2 Hz)."""
MAV_CMD_REQUEST_MESSAGE = 512
MSG_GPS_GLOBAL_ORIGIN = 49
ORIGIN_REQUEST_PERIOD_S = 1.0
"""With a field origin configured, GPS_GLOBAL_ORIGIN is requested this often (s) until it comes
(:mod:`agri_mavlink_bridge.vehicle_frame`); positions count as unknown till then."""
FLIGHT_OK_TELEMETRY_AGE_S = 0.5
"""``flight_health.flying`` needs a position this fresh: 25 missed LOCAL_POSITION_NED at 50 Hz tell a dropped link
1 s before the HEARTBEAT timeout does (4 m less of the fleet flying on at the 4 m/s cruise). 0.3 s held
a 3-drone mavlink-sim fleet once for nothing at load 9 (the simulated vehicles' process stalled)."""


@dataclass
class BridgeCounters:
    """Counted faults (all logged once each)."""

    wrong_system: int = 0
    nacks: int = 0
    ack_timeouts: int = 0
    unexpected: int = 0
    setpoints_sent: int = 0
    holds_sent: int = 0


class Bridge(BridgeFence, BridgeStream):
    """One drone's bridge over a :class:`MavLink`."""

    def __init__(self, config: BridgeConfig, key: SigningKey | None = None,
                 clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        """``clock`` and ``sleep`` default to the wall clock; a co-simulation passes its own pair."""
        self.config = config
        self.clock = clock
        self.sleep = sleep
        self.link = MavLink(config, key)
        self.failsafe = Failsafe(config.command_timeout_s, config.heartbeat_timeout_s)
        self.telemetry = TelemetryTracker(config.autopilot, config.target_system,
                                          frame=VehicleFrame(config.field_origin))
        self._next_origin_request_s = -math.inf
        self.counters = BridgeCounters()
        self.decision = FailsafeDecision(LinkState.NO_LINK, HoldReason.NONE, spray_on=False)
        self._reference: Trajectory | None = None
        self._reference_start_s = 0.0
        self._fleet_clock = FleetClock()
        self.flying_reference = False
        """The last tick streamed the reference (link up, no failsafe hold, the vehicle taking setpoints):
        what ``flight_health.flying`` reports to the fleet hold supervisor."""
        self._hold: Setpoint | None = None
        self._spray_sent: bool | None = None
        self._spray_sent_s = -math.inf
        self._last_gcs_heartbeat_s = -math.inf
        self._opened_s = math.nan
        self._warned_unreachable = False
        self._acks: dict[int, int] = {}
        self.latency = LatencyEstimator()
        self.autostart: AutoStart | None = None
        if config.auto_start:
            p1, p2, p3 = set_mode_params(config.autopilot, config.guided_mode)
            self.autostart = AutoStart(CommandLong(MAV_CMD_DO_SET_MODE, (p1, p2, p3, 0, 0, 0, 0)),
                                       wait_for_fleet_start=config.wait_for_fleet_start)
        self.start_gate = FleetStartGate() if config.wait_for_fleet_start and not config.auto_start else None
        self._next_timesync_s = -math.inf
        self.fence_upload: FenceUpload | None = None
        """The latest fence upload (:meth:`BridgeFence.start_fence_upload`), driven by poll and tick."""
        self._fence_wanted: tuple[FenceItem, ...] | None = None
        self._fence_retry_s = -math.inf
        self._fence_enabled = False
        self._joined = False
        self._valve_refused = False
        self._prestream_hold: Setpoint | None = None
        self._guid_options: int | None = None
        self._param_request_due_s, self._warned_guid_options = -math.inf, False
        self._fence_enable_due_s = math.inf
        self.last_setpoint: Setpoint | None = None
        self.on_setpoint: Callable[[Setpoint], None] | None = None
        self.on_telemetry: Callable[[str], None] | None = None
        self.after_tick: Callable[[Any], None] | None = None

    # ---- inputs -------------------------------------------------------------------------------
    def on_command(self, cmd: ControlCommand) -> None:
        """A controller command (the liveness signal, spray and, in attitude mode, the setpoint)."""
        self.failsafe.on_command(cmd, self.clock())

    def on_reference(self, traj: Trajectory, start_s: float | None = None) -> None:
        """The drone's reference trajectory; ``start_s`` is the monotonic time of t = 0 (now if None)."""
        self._reference = traj
        self._reference_start_s = self.clock() if start_s is None else start_s
        self._joined = False

    def on_fleet_hold(self, clock: FleetClock) -> None:
        """The fleet's hold history, its instants in this bridge's clock (monotonic s): the streamed
        reference stops and goes on with the fleet (:mod:`agri_common.fleet_clock`)."""
        self._fleet_clock = clock
        if self.autostart is not None:
            self.autostart.fleet_clock = clock

    def on_fleet_start(self, start_s: float) -> None:
        """The fleet's one start time (monotonic s; ``wait_for_fleet_start``)."""
        if self.autostart is not None:
            self.autostart.set_fleet_start(start_s)
        if self.start_gate is not None:
            self.start_gate.set_fleet_start(start_s)

    def _reference_now(self, now_s: float) -> tuple[Trajectory, float] | None:
        start = self._flight_start_s()
        if self._reference is None or math.isnan(start):
            return None
        return self._reference, self._fleet_clock.reference_time_s(now_s, start)

    def rejoin_lag_s(self) -> float:
        """In a fleet hold: how many reference seconds behind its reference the drone stopped (0 within
        :data:`REJOIN_RADIUS_M` of it, or outside a hold, or without a position)."""
        now = self.clock()
        ref = self._reference_now(now)
        snap = self.snapshot()
        if ref is None or not self._fleet_clock.holding or not snap.have_position:
            return 0.0
        return rejoin_lag_s(ref[0], ref[1], snap.position_m)

    def _waiting_to_rejoin(self) -> bool:
        """Held, stopped behind its reference (farther than REJOIN_RADIUS_M), and the fleet not yet rewound
        to it: hold where it is. A drone at or ahead of its stopped reference flies to it (a short way back
        along its own path: GUID_TIMEOUT's run-on)."""
        clock = self._fleet_clock
        if not clock.holding or clock.rewound or self.config.setpoint_mode is SetpointMode.ATTITUDE:
            return False
        return self.rejoin_lag_s() >= MIN_REJOIN_LAG_S

    @property
    def telemetry_fresh(self) -> bool:
        """HEARTBEAT and position telemetry fresh."""
        return self.link_ok and self.clock() - self.snapshot().position_time_s <= FLIGHT_OK_TELEMETRY_AGE_S

    @property
    def flight_ok(self) -> bool:
        """What ``flight_health.flying`` tells the fleet hold supervisor: flying the reference, or (auto start) done
        with it and landing or landed."""
        if self.flying_reference:
            # the position stream (50 Hz) stops at once when the radio does; the HEARTBEAT timeout takes 1.5 s
            return self.telemetry_fresh
        return self.autostart is not None and self.autostart.stage in (Stage.LANDING, Stage.DONE)

    @property
    def ready_for_fleet_start(self) -> bool:
        """Airborne at the take-off height and waiting for (or past) the fleet start."""
        if self.start_gate is not None:
            return self.start_gate.ready
        return self.autostart is not None and self.autostart.ready

    @property
    def reference_start_s(self) -> float | None:
        """Monotonic time of the streamed reference's t = 0: with ``auto_start`` once the autopilot's own
        take-off is done (None before), else when the reference came (or its stamp); None without one."""
        if self._reference is None:
            return None
        if self.autostart is not None or self.start_gate is not None:
            start = self._flight_start_s()
            return None if math.isnan(start) else start
        return self._reference_start_s

    def _flight_start_s(self) -> float:
        if self.autostart is not None:
            return self.autostart.flight_start_s
        if self.start_gate is not None:
            return self.start_gate.flight_start_s
        return self._reference_start_s

    def position_sample_time_s(self) -> float:
        """Monotonic time at which the vehicle measured its latest position: its ``time_boot_ms`` through
        the TIMESYNC clock offset, else (offset unknown or implausible) the time it was received."""
        snap = self.telemetry.snapshot()
        if snap.position_boot_ms >= 0:
            local = self.latency.local_time_s(snap.position_boot_ms, self.clock())
            if local is not None:
                return local
        return snap.position_time_s

    # ---- outputs ------------------------------------------------------------------------------
    def snapshot(self) -> VehicleSnapshot:
        """Latest telemetry (ENU/FLU)."""
        return self.telemetry.snapshot()

    def state(self) -> DroneStateCore:
        """Core state for the state topic (spray reported off whenever the link is down)."""
        return self.snapshot().to_state(self.config.mass_kg, spraying=self.spraying,
                                        holding=self.decision.state is LinkState.HOLD)

    @property
    def link_ok(self) -> bool:
        """HEARTBEAT within the timeout."""
        return self.failsafe.heartbeat_fresh(self.clock())

    @property
    def spraying(self) -> bool:
        """Spray as far as we know: on only when commanded on and the link and positions are fresh (the
        controllers take the reference time up to which their vehicle sprayed from it)."""
        return bool(self._spray_sent) and self.telemetry_fresh and not self._valve_refused

    # ---- the loop -----------------------------------------------------------------------------
    def poll(self) -> int:
        """Read every waiting message; returns how many telemetry messages were used."""
        now = self.clock()
        if not self.link.ensure_open(now):
            return 0
        if math.isnan(self._opened_s):
            self._opened_s = now
        used = 0
        for msg in self.link.messages():
            used += int(self._handle(msg, now))
        events = self.telemetry.frame_events
        while events:
            event = events.pop(0)
            LOG.log(event.level, "%s", event.text)
        return used

    def _handle(self, msg: Any, now_s: float) -> bool:
        kind = msg.get_type()
        if kind == "HEARTBEAT" and (msg.type == MAV_TYPE_GCS or msg.autopilot == MAV_AUTOPILOT_INVALID):
            return False  # a GCS, or a companion computer or router: not the autopilot, whose link counts
        if msg.get_srcSystem() != self.config.target_system:
            self.counters.wrong_system += 1
            if self.counters.wrong_system == 1:
                LOG.warning("ignoring MAVLink from system %d (expected %d)", msg.get_srcSystem(),
                            self.config.target_system)
            return False
        if kind == "COMMAND_ACK":
            self._acks[int(msg.command)] = int(msg.result)
            return False
        if kind == "HEARTBEAT":
            first = self.telemetry.snapshot().heartbeat_count == 0 or not self.failsafe.heartbeat_fresh(now_s)
            self.failsafe.on_heartbeat(now_s)
            self.telemetry.update(msg, now_s)
            if first:
                self._request_streams()
            return True
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"):
            self._on_mission(msg, kind, now_s)
            return False
        if kind == "TIMESYNC":
            if int(msg.tc1) != 0:  # a reply to ours (a request from the vehicle has tc1 = 0: not answered)
                self.latency.on_reply(int(msg.ts1), now_s, int(msg.tc1))
            return False
        if kind == "PARAM_VALUE":
            self._on_param_value(msg)
            return False
        if kind == "STATUSTEXT":
            LOG.info("vehicle: %s", msg.text)
            return False
        if self.telemetry.update(msg, now_s):
            if self.on_telemetry is not None:
                self.on_telemetry(kind)
            return True
        self.counters.unexpected += 1
        return False

    def _request_streams(self) -> None:
        for _name, msg_id, fraction in STREAMS_HZ:
            self.link.request_interval(msg_id, fraction * self.config.telemetry_rate_hz)

    def tick(self) -> FailsafeDecision:
        """One setpoint period: failsafe, stream, spray, GCS heartbeat, reconnection."""
        now = self.clock()
        if not self.link.ensure_open(now):
            return self.decision
        if math.isnan(self._opened_s):
            self._opened_s = now
        if now - self._last_gcs_heartbeat_s >= 1.0:
            self._last_gcs_heartbeat_s = now
            self.link.send_heartbeat()
        self.link.persist_signing(now)
        if now >= self._next_timesync_s and self.failsafe.heartbeat_fresh(now):
            self._next_timesync_s = now + self.config.timesync_period_s
            self.link.send_timesync(self.latency.request(now))
        if (self.telemetry.frame.needs_origin and now >= self._next_origin_request_s
                and self.failsafe.heartbeat_fresh(now)):
            self._next_origin_request_s = now + ORIGIN_REQUEST_PERIOD_S
            request = (float(MSG_GPS_GLOBAL_ORIGIN), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            self.link.send_command(CommandLong(MAV_CMD_REQUEST_MESSAGE, request))
        self._tick_fence(now)
        have_ref = self._reference is not None or self.config.setpoint_mode is SetpointMode.ATTITUDE
        d = self.failsafe.tick(now, have_reference=have_ref)
        self.decision = d
        self.flying_reference = False
        if d.link_lost:
            LOG.error("HEARTBEAT lost for %.1f s on %s: link down, spray taken as off",
                      self.failsafe.link_down_for_s(now), self.config.connection_url)
            self._spray_sent = None
            self._hold = None
            self.telemetry.forget_position()  # stale from now on: after the link returns, a fresh one is needed
        if not d.link_ok:
            self._check_unreachable(now)
            taking_off = (self.autostart is not None and not self.autostart.streaming) or (
                self.start_gate is not None and not self.start_gate.streaming)
            if self.failsafe.link_losses and self._vehicle_accepts_setpoints() and not taking_off:
                # best effort: the uplink may still work (never during the autopilot's own take-off,
                # whose climb a target would cut short); a brake where it is, not a hold at the stale
                # position the bridge last saw
                self._send_setpoint(brake_target())
                self.counters.holds_sent += 1
            self._update_spray(False, now)
            return d
        if d.link_restored:
            self._hold = None
            self._spray_sent = None  # re-send the spray state at once
            snap = self.snapshot()
            LOG.info("link up on %s: vehicle mode %s, %s", self.config.connection_url, snap.mode,
                     "armed" if snap.armed else "disarmed")
            self._warned_unreachable = False
        fence_ok = not self.config.require_fence or self.fence_ready
        if self.autostart is not None and fence_ok:  # no take-off before the vehicle holds its fence
            start_cmd = self.autostart.step(now, self.snapshot(), self.config.guided_mode, self._reference, self._acks)
            if start_cmd is not None:
                self.link.send_command(start_cmd)
        if self.start_gate is not None:
            self.start_gate.step(now, self.snapshot(), self.config.guided_mode, self._reference)
        # nothing is flown before the vehicle is placed on the field (its frame known) and reports a position
        streaming = (self._vehicle_accepts_setpoints() and fence_ok and self.snapshot().have_position
                     and self._attitude_thrust_ok(now))
        held_back = (self.autostart is not None and not self.autostart.streaming) or (
            self.start_gate is not None and not self.start_gate.streaming)
        if held_back:  # the take-off (the autopilot's or the operator's), then the wait for the fleet start
            streaming = False
            if fence_ok and (pre := self._offboard_prestream()) is not None:
                self._send_setpoint(pre)
                self.counters.holds_sent += 1
        if d.state is LinkState.HOLD:
            if d.hold_entered:
                self._hold = None
                if d.hold_reason is not HoldReason.NO_COMMAND_YET:
                    LOG.warning("hold: %s", d.hold_reason.value)
            sp = self._hold_setpoint() if d.hold_reason is not HoldReason.NO_COMMAND_YET else None
            holding = True
        elif self._waiting_to_rejoin():
            if self._hold is None:
                LOG.warning("fleet hold: %.1f m from the stopped reference: holding here until the fleet's "
                            "reference is rewound to this drone", self._distance_to_reference(now))
            sp, holding = self._hold_setpoint(), True
        elif self._must_join_first(now):
            sp, holding = self._hold_setpoint(), True
        else:
            self._hold = None
            sp, holding = self._active_setpoint(now), False
        if sp is not None and streaming:
            self._send_setpoint(sp)
            if holding:
                self.counters.holds_sent += 1
            else:
                self.flying_reference = True
        self._update_spray(d.spray_on, now)
        return d

    def close(self) -> None:
        """Spray off (best effort) and close the link."""
        if self.link.is_open and self.link_ok:
            self.link.send_command(spray_command(self.config, False))
        self.link.close()

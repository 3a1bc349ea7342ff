"""The ArduCopter behaviour of the MAVLink vehicle endpoint (transport-free, vehicle time in s).

:class:`CopterAutopilot` takes decoded MAVLink messages from the ground station
(:meth:`handle`), runs the autopilot's clocks (:meth:`periodic`: boot stages,
HEARTBEATs, streams, GUID_TIMEOUT, landing and auto-disarm) and tells the inner
loops what to track (:meth:`target`). Outgoing messages are queued on
``outbox``. Behaviour and texts follow ArduCopter 4.6 as recorded in
``shared/reference/arducopter-guided.md``:

- HEARTBEAT 1 Hz, plus one at once on every mode change; base_mode 0x01 custom,
  0x10 stabilize, 0x40 manual input always, 0x08 while the horizontal position
  controller runs, 0x80 armed; system_status BOOT until ready, STANDBY, ACTIVE
  when armed and airborne;
- COMMAND_LONG -> COMMAND_ACK to the sender; unknown commands UNSUPPORTED;
  DO_SET_MODE with an unknown mode: "No such mode <uint8>" and FAILED;
- SET_MODE: no ACK, the HEARTBEAT answers;
- arming refused with "Arm: ..." STATUSTEXT lines until the EKF has a position;
- GUIDED targets: position (never times out), velocity and acceleration
  (GUID_TIMEOUT, then zero velocity: brake and hold), attitude (GUID_TIMEOUT,
  then level with zero climb); thrust is a climb rate unless GUID_OPTIONS bit 3;
- TIMESYNC with tc1 = 0 answered with tc1 = vehicle time (ns) and ts1 echoed;
- HOME_POSITION and GPS_GLOBAL_ORIGIN at origin set and at arming, GPS_GLOBAL_ORIGIN also on
  MAV_CMD_REQUEST_MESSAGE 49; the EKF origin is the field's, or (``ekf_origin_at_home``) the home
  rounded to degE7, and LOCAL_POSITION_NED and the targets it takes are from it;
- fence upload, DO_FENCE_ENABLE and the breach (RTL): :mod:`agri_sim.mavlink_vehicle_fence`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from agri_common.types import DroneStateCore, FloatArray
from agri_mavlink_bridge.modes import COPTER_MODES
from agri_sim.mavlink_vehicle_command import CommandHandler
from agri_sim.mavlink_vehicle_config import COPTER_PARAM_COUNT, CopterParams, EndpointConfig
from agri_sim.mavlink_vehicle_control import GuidedTarget, TargetKind
from agri_sim.mavlink_vehicle_fence import VehicleFence
from agri_sim.mavlink_vehicle_guided import (
    Submode,
    attitude_target_from_msg,
    braking_target,
    position_target_from_msg,
    propagated_target,
)
from agri_sim.mavlink_vehicle_streams import GeoHome, StreamScheduler, ekf_origin_enu_m
from agri_sim.mavlink_vehicle_telemetry import AutopilotTelemetry

STABILIZE, ALT_HOLD, GUIDED, LOITER, RTL, LAND, BRAKE, GUIDED_NOGPS = (
    COPTER_MODES[n] for n in ("STABILIZE", "ALT_HOLD", "GUIDED", "LOITER", "RTL", "LAND", "BRAKE", "GUIDED_NOGPS"))
SUPPORTED_MODES = frozenset({STABILIZE, ALT_HOLD, GUIDED, LOITER, RTL, LAND, BRAKE, GUIDED_NOGPS})
NEEDS_POSITION = frozenset({GUIDED, LOITER, RTL, BRAKE})
ARMABLE = frozenset({STABILIZE, ALT_HOLD, GUIDED, LOITER, GUIDED_NOGPS})
MAV_STATE_BOOT, MAV_STATE_STANDBY, MAV_STATE_ACTIVE = 1, 3, 4
SEV_CRITICAL, SEV_WARNING, SEV_INFO = 2, 4, 6
AIRBORNE_ALT_M = 1.0
"""Height above home at which land_complete clears after a takeoff (m)."""
TOUCHDOWN_DISARM_S = 2.0


class CopterAutopilot(AutopilotTelemetry):
    """One simulated ArduCopter (see the module doc). ``home_enu_m`` is where it boots."""

    def __init__(self, config: EndpointConfig, home_enu_m: FloatArray, geo_home: GeoHome | None = None) -> None:
        self.config = config
        self.params: dict[str, float] = dict(config.params.__dict__)
        self.enc = mavlink2.MAVLink(None, srcSystem=config.system_id, srcComponent=config.component_id)
        self.outbox: list[Any] = []
        self.streams = StreamScheduler()
        self.home_enu_m = np.asarray(home_enu_m, dtype=np.float64).copy()
        self.geo_home = geo_home if geo_home is not None else GeoHome()
        self.local_origin_enu_m = ekf_origin_enu_m(self.geo_home, self.home_enu_m) if config.ekf_origin_at_home \
            else np.zeros(3)
        """Where the EKF origin lies in the field frame (m): its local positions and targets are from here."""
        self.mode = STABILIZE
        self.armed = False
        self.land_complete = True
        self.submode = Submode.NONE
        self.spray_on = False
        self.gcs = (255, 190)
        self._target = GuidedTarget(TargetKind.IDLE)
        self._target_s = 0.0
        self._takeoff_alt_m = 0.0
        self._next_heartbeat_s = config.boot.first_heartbeat_s
        self._announced: set[str] = set()
        self._touchdown_s = math.nan
        self._idle_since_s = math.nan
        self._next_prearm_s = 30.0
        self._state: DroneStateCore | None = None
        self._ready_flag = False
        self._brake: tuple[float, FloatArray, FloatArray] | None = None
        self.commands = CommandHandler(self)
        self.fence = VehicleFence(self)
        self.param_generation = 0
        """Incremented by every accepted PARAM_SET (the server then rebuilds the inner-loop gains)."""

    # ---- helpers ------------------------------------------------------------------------------
    def send(self, msg: Any) -> None:
        """Queue a message for the ground station."""
        self.outbox.append(msg)

    def text(self, severity: int, line: str) -> None:
        """STATUSTEXT (50 characters at most, as on the wire)."""
        self.send(self.enc.statustext_encode(severity, line.encode("ascii")[:50]))

    def copter_params(self) -> CopterParams:
        """The current parameter values (validated)."""
        return CopterParams(**self.params)

    def param_value(self, name: str) -> Any:
        """PARAM_VALUE for ``name`` (index 65535 like ArduPilot's by-name replies)."""
        return self.enc.param_value_encode(name.encode("ascii"), float(self.params[name]), 9, COPTER_PARAM_COUNT,
                                           65535)

    def ready(self, now_s: float) -> bool:
        """Past "ArduPilot Ready"."""
        return now_s >= self.config.boot.ready_s

    def have_position(self, now_s: float) -> bool:
        """The EKF uses GPS (arming and position modes allowed)."""
        return now_s >= self.config.boot.position_s

    def height_m(self) -> float:
        """Height above home (m)."""
        return 0.0 if self._state is None else float(self._state.position_m[2] - self.home_enu_m[2])

    def position_enu(self) -> FloatArray:
        """Current position (home if no state yet)."""
        return self.home_enu_m.copy() if self._state is None else self._state.position_m.copy()

    def yaw_enu(self) -> float:
        """Current heading (ENU)."""
        return 0.0 if self._state is None else float(self._state.attitude_rad[2])

    # ---- mode, arming -------------------------------------------------------------------------
    def set_mode(self, custom_mode: int, now_s: float) -> tuple[bool, str]:
        """Change mode as ArduCopter's set_mode: (ok, failure text)."""
        mode = int(custom_mode) & 0xFF if int(custom_mode) > 255 else int(custom_mode)
        if mode not in COPTER_MODES.values():
            return False, f"No such mode {mode}"
        if mode not in SUPPORTED_MODES:
            return False, f"Flight mode change failed {mode}"
        if self.armed and mode in NEEDS_POSITION and not self.have_position(now_s):
            return False, "Mode change failed: requires position"
        if mode == self.mode:
            return True, ""
        self.mode = mode
        self._enter_mode(now_s)
        self.send(self.heartbeat(now_s))
        return True, ""

    def _enter_mode(self, now_s: float) -> None:
        p = self.position_enu()
        if self.mode in (GUIDED, LOITER, BRAKE):
            self.submode = Submode.POS
            self._target = GuidedTarget(TargetKind.POSITION, position_m=p, yaw_rad=self.yaw_enu())
        elif self.mode == GUIDED_NOGPS:
            self.submode = Submode.ANGLE
            self._target = GuidedTarget(TargetKind.ATTITUDE, attitude_rad=np.array([0.0, 0.0, self.yaw_enu()]))
        elif self.mode == RTL:
            self.submode = Submode.POS
            rtl_up = max(self.params["RTL_ALT"] / 100.0, self.height_m())
            self._target = GuidedTarget(TargetKind.POSITION, position_m=np.array(
                [self.home_enu_m[0], self.home_enu_m[1], self.home_enu_m[2] + rtl_up]), yaw_rad=self.yaw_enu())
        else:
            self.submode = Submode.NONE
            self._target = GuidedTarget(TargetKind.ATTITUDE, attitude_rad=np.array([0.0, 0.0, self.yaw_enu()]),
                                        climb_rate_mps=0.0)
        self._target_s = now_s
        self._brake = None

    def arm_failures(self, now_s: float) -> list[str]:
        """The "Arm: ..." reasons ArduCopter gives at this point of its boot (empty: armable)."""
        b = self.config.boot
        if not self.ready(now_s):
            return ["System not initialised"]
        out: list[str] = []
        if self.mode not in ARMABLE:
            out.append("Mode not armable")
        attitude_ok = now_s >= b.attitude_s
        if not attitude_ok:
            out.append("Need Alt Estimate")
        if now_s < b.accels_consistent_s:
            out.append("Accels inconsistent")
        elif now_s < b.gyros_consistent_s:
            out.append("Gyros inconsistent")
        if not attitude_ok:
            out.append("EKF attitude is bad")
        if now_s < b.home_s:
            out.append("AHRS: waiting for home")
        elif not self.have_position(now_s):
            out.append("Need Position Estimate")
        return out

    def arm(self, now_s: float) -> None:
        """Arm (checks already passed)."""
        self.armed = True
        self.land_complete = True
        self._idle_since_s = now_s
        self.text(SEV_INFO, "Arming motors")
        self._send_home(now_s)

    def disarm(self, now_s: float) -> None:
        """Disarm: motors stop, spray valve closes."""
        del now_s
        self.armed = False
        self.spray_on = False
        self.submode = Submode.POS if self.mode in (GUIDED, LOITER, BRAKE) else Submode.NONE
        self.text(SEV_INFO, "Disarming motors")

    def start_takeoff(self, altitude_m: float, now_s: float) -> None:
        """GUIDED takeoff to ``altitude_m`` above home."""
        self.submode = Submode.TAKEOFF
        self._takeoff_alt_m = altitude_m
        p = self.position_enu()
        p[2] = self.home_enu_m[2] + altitude_m
        climb = self.params["WPNAV_SPEED_UP"] / 100.0
        self._target = GuidedTarget(TargetKind.POSITION, position_m=p, yaw_rad=self.yaw_enu(), max_climb_mps=climb)
        self._target_s = now_s
        self._brake = None

    # ---- guided targets -----------------------------------------------------------------------
    def on_position_target(self, msg: Any, now_s: float) -> None:
        """SET_POSITION_TARGET_LOCAL_NED (frame LOCAL_NED only) while in GUIDED."""
        if self.mode != GUIDED or not self.armed or self.land_complete or int(msg.coordinate_frame) != 1:
            return  # on the ground ArduCopter only runs ground handling; a takeoff is not interrupted
        self.submode, self._target = position_target_from_msg(
            msg, self.position_enu(), self.params["PILOT_SPEED_UP"] / 100.0, self.params["PILOT_SPEED_DN"] / 100.0,
            self.local_origin_enu_m)
        self._target_s = now_s
        self._brake = None

    def on_attitude_target(self, msg: Any, now_s: float) -> None:
        """SET_ATTITUDE_TARGET while in GUIDED or GUIDED_NOGPS."""
        if self.mode not in (GUIDED, GUIDED_NOGPS) or not self.armed or self.land_complete:
            return
        self._target = attitude_target_from_msg(msg, self.yaw_enu(), self.params["PILOT_SPEED_UP"] / 100.0,
                                                self.params["PILOT_SPEED_DN"] / 100.0,
                                                self.copter_params().thrust_as_thrust)
        self.submode = Submode.ANGLE
        self._target_s = now_s
        self._brake = None

    def target(self, now_s: float) -> GuidedTarget:
        """What the inner loops track now (GUID_TIMEOUT applied)."""
        if not self.armed or (self.land_complete and self.submode is not Submode.TAKEOFF and self.mode != LAND):
            return GuidedTarget(TargetKind.IDLE)
        if self.mode in (LAND,) or (self.mode == RTL and self._rtl_descending()):
            p = self.position_enu()
            return GuidedTarget(TargetKind.VELOCITY, position_m=p, velocity_mps=np.array(
                [0.0, 0.0, -self.params["LAND_SPEED"] / 100.0]), max_descent_mps=self.params["LAND_SPEED"] / 100.0)
        timed_out = now_s - self._target_s > self.params["GUID_TIMEOUT"]
        t = self._target
        if timed_out and self.submode is Submode.VELACCEL:
            # ArduPilot zeroes the velocity target and shapes the stop at the acceleration limit, staying in
            # the velocity sub-mode; here: a braking trajectory from where the timeout found the drone
            if self._brake is None:
                self._brake = (now_s, self.position_enu(), self._velocity_enu())
            return self._braking_target(now_s)
        moved = propagated_target(t, self.submode, now_s - self._target_s, self.params["GUID_TIMEOUT"])
        return t if moved is None else moved

    @property
    def braking(self) -> bool:
        """GUID_TIMEOUT expired on a velocity target: braking to a hold."""
        return self._brake is not None and self.submode is Submode.VELACCEL

    def _velocity_enu(self) -> FloatArray:
        return np.zeros(3) if self._state is None else self._state.velocity_mps.copy()

    def _braking_target(self, now_s: float) -> GuidedTarget:
        assert self._brake is not None
        t0, p0, v0 = self._brake
        return braking_target(now_s - t0, p0, v0, 0.75 * self.params["WPNAV_ACCEL"] / 100.0, self._target.yaw_rad)

    def _rtl_descending(self) -> bool:
        d = self.position_enu()[0:2] - self.home_enu_m[0:2]
        return float(np.hypot(d[0], d[1])) < 1.0

    # ---- messages and clocks ------------------------------------------------------------------
    def handle(self, msg: Any, now_s: float) -> None:
        """One decoded message from a ground station."""
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            return
        self.gcs = (msg.get_srcSystem(), msg.get_srcComponent())
        target = getattr(msg, "target_system", self.config.system_id)
        if target not in (0, self.config.system_id):
            return
        if kind == "COMMAND_LONG":
            self.commands.command_long(msg, now_s)
        elif kind == "SET_MODE":
            if int(msg.base_mode) & 1:
                ok, why = self.set_mode(int(msg.custom_mode), now_s)
                if not ok:
                    self.text(SEV_WARNING, why)
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            self.on_position_target(msg, now_s)
        elif kind == "MISSION_COUNT":
            self.fence.on_count(msg)
        elif kind == "MISSION_ITEM_INT":
            self.fence.on_item(msg)
        elif kind == "SET_ATTITUDE_TARGET":
            self.on_attitude_target(msg, now_s)
        elif kind == "REQUEST_DATA_STREAM":
            self.streams.set_stream(int(msg.req_stream_id), float(msg.req_message_rate), bool(msg.start_stop))
        elif kind in ("PARAM_REQUEST_READ", "PARAM_SET"):
            self.commands.param(msg)
        elif kind == "TIMESYNC" and int(msg.tc1) == 0:  # GCS_MAVLINK::handle_timesync: tc1 = our time, ts1 echoed
            self.send(self.enc.timesync_encode(int(now_s * 1e9), int(msg.ts1)))

    def base_mode(self) -> int:
        """HEARTBEAT base_mode bits as ArduCopter computes them."""
        bits = 0x01 | 0x10 | 0x40
        pos_xy = self.mode in (GUIDED, LOITER, RTL, LAND, BRAKE) and self.submode is not Submode.ANGLE
        if pos_xy or not self._ready_flag:
            bits |= 0x08
        if self.armed:
            bits |= 0x80
        return bits

    def system_status(self) -> int:
        """MAV_STATE: BOOT, STANDBY, or ACTIVE when armed and airborne."""
        if not self._ready_flag:
            return MAV_STATE_BOOT
        return MAV_STATE_ACTIVE if self.armed and not self.land_complete else MAV_STATE_STANDBY

    def heartbeat(self, now_s: float) -> Any:
        """HEARTBEAT (QUADROTOR, ARDUPILOTMEGA)."""
        del now_s
        return self.enc.heartbeat_encode(2, 3, self.base_mode(), self.mode, self.system_status())

    def _boot_events(self, now_s: float) -> None:
        b = self.config.boot
        events = ((b.ready_s, "ready", "ArduPilot Ready"), (b.home_s, "home", "EKF3 IMU0 origin set"),
                  (b.position_s, "position", "EKF3 IMU0 is using GPS"))
        for t, key, line in events:
            if now_s >= t and key not in self._announced:
                self._announced.add(key)
                self.text(SEV_INFO, line)
                if key == "ready":
                    self._ready_flag = True
                if key == "home":
                    self._send_home(now_s)
        if self.ready(now_s) and not self.have_position(now_s) and now_s >= self._next_prearm_s:
            self._next_prearm_s = now_s + 30.0
            self.text(SEV_CRITICAL, "PreArm: Need Position Estimate")

    def _flight_logic(self, now_s: float) -> None:
        if self._state is not None and self.fence.check(self._state.position_m, self.armed and not self.land_complete):
            self.text(SEV_CRITICAL, "Fence Breach")
            if self.mode != RTL:
                self.set_mode(RTL, now_s)  # FENCE_ACTION 1
        if not self.armed or self._state is None:
            return
        s = self._state
        h = self.height_m()
        if self.land_complete and self.submode is Submode.TAKEOFF and h > AIRBORNE_ALT_M:
            self.land_complete = False
        if self.submode is Submode.TAKEOFF and h >= self._takeoff_alt_m - 0.1:
            self.submode = Submode.POS
        descending = self.mode == LAND or (self.mode == RTL and self._rtl_descending())
        if not self.land_complete and descending and s.landed:
            if math.isnan(self._touchdown_s):
                self._touchdown_s = now_s
                speed = float(np.linalg.norm(s.velocity_mps))
                self.text(SEV_INFO, f"SIM Hit ground at {max(speed, self.params['LAND_SPEED'] / 100.0):f} m/s")
            if now_s - self._touchdown_s >= TOUCHDOWN_DISARM_S:
                self.land_complete = True
                self._touchdown_s = math.nan
                self.disarm(now_s)
                return
        if self.land_complete and self.submode is not Submode.TAKEOFF:
            if math.isnan(self._idle_since_s):
                self._idle_since_s = now_s
            if now_s - self._idle_since_s >= self.params["DISARM_DELAY"] > 0:
                self.disarm(now_s)
        else:
            self._idle_since_s = math.nan

    def periodic(self, now_s: float, state: DroneStateCore) -> None:
        """Advance the clocks: boot, HEARTBEAT, landing/disarm, streams."""
        self._state = state
        self._boot_events(now_s)
        if now_s >= self._next_heartbeat_s:
            self.send(self.heartbeat(now_s))
            self._next_heartbeat_s = max(self._next_heartbeat_s + 1.0, now_s + 0.5)
        self._flight_logic(now_s)
        if not self.ready(now_s):
            return
        for msg_id in self.streams.due(now_s):
            msg = self._stream_message(msg_id, now_s, state)
            if msg is not None:
                self.send(msg)

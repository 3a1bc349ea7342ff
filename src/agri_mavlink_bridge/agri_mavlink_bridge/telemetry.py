"""Telemetry: MAVLink messages from the vehicle -> one ENU/FLU vehicle snapshot.

:class:`TelemetryTracker` takes decoded pymavlink messages (HEARTBEAT,
LOCAL_POSITION_NED, ATTITUDE, GLOBAL_POSITION_INT, SYS_STATUS, BATTERY_STATUS)
and keeps the latest values, converted from NED/FRD with :mod:`frames`.
Messages from another system id are counted and ignored.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from agri_common.types import DroneStateCore, FloatArray
from agri_mavlink_bridge.config import Autopilot
from agri_mavlink_bridge.frames import euler_ned_to_enu, frd_to_flu, ned_to_enu
from agri_mavlink_bridge.modes import MAV_MODE_FLAG_SAFETY_ARMED, mode_name
from agri_mavlink_bridge.vehicle_frame import FrameEvent, VehicleFrame

TELEMETRY_TYPES = frozenset(
    {"HEARTBEAT", "LOCAL_POSITION_NED", "ATTITUDE", "GLOBAL_POSITION_INT", "SYS_STATUS", "BATTERY_STATUS",
     "GPS_GLOBAL_ORIGIN"}
)
LANDED_ALT_M = 0.3
"""Relative altitude below which a slow vehicle counts as landed (m)."""
LANDED_SPEED_MPS = 0.3
LOW_BATTERY_PERCENT = 15
PAIR_TOLERANCE_S = 0.1
"""The frame's vertical offset pairs a GLOBAL_POSITION_INT with a LOCAL_POSITION_NED at most this far apart in
``time_boot_ms`` (s), the local up carried to the other's instant by its vertical velocity."""


@dataclass
class TelemetryCounters:
    """What the tracker saw (counts of messages by kind)."""

    accepted: int = 0
    wrong_system: int = 0
    other_types: int = 0


@dataclass(frozen=True)
class VehicleSnapshot:
    """The latest telemetry of the vehicle (ENU world, FLU body, SI). Positions are in the field frame
    (:mod:`agri_mavlink_bridge.vehicle_frame`); ``have_position`` is False until that frame is known."""

    position_m: FloatArray
    velocity_mps: FloatArray
    attitude_rad: FloatArray
    body_rate_radps: FloatArray
    relative_alt_m: float
    armed: bool
    mode: str
    base_mode: int
    custom_mode: int
    system_status: int
    healthy: bool
    battery_percent: int
    have_position: bool
    have_attitude: bool
    heartbeat_count: int
    position_time_s: float
    position_boot_ms: int = -1
    """``time_boot_ms`` of the latest LOCAL_POSITION_NED (-1 before one)."""

    def to_state(self, mass_kg: float, spraying: bool, holding: bool) -> DroneStateCore:
        """Core state for the /drone_<i>/state topic (tank unknown: 0 L)."""
        speed = float(np.linalg.norm(self.velocity_mps))
        landed = (not self.armed) or (self.relative_alt_m < LANDED_ALT_M and speed < LANDED_SPEED_MPS)
        return DroneStateCore(
            position_m=self.position_m, velocity_mps=self.velocity_mps, attitude_rad=self.attitude_rad,
            body_rate_radps=self.body_rate_radps, mass_kg=mass_kg, tank_l=0.0, spraying=spraying,
            landed=landed, holding=holding,
        )


@dataclass
class TelemetryTracker:
    """Accumulates vehicle telemetry; ``update`` returns True when the message was used."""

    autopilot: Autopilot
    target_system: int
    counters: TelemetryCounters = field(default_factory=TelemetryCounters)
    _pos_ned: FloatArray = field(default_factory=lambda: np.zeros(3))
    _vel_ned: FloatArray = field(default_factory=lambda: np.zeros(3))
    _rpy_ned: FloatArray = field(default_factory=lambda: np.array([0.0, 0.0, math.pi / 2]))
    _rates_frd: FloatArray = field(default_factory=lambda: np.zeros(3))
    _relative_alt_m: float = 0.0
    _base_mode: int = 0
    _custom_mode: int = 0
    _system_status: int = 0
    _healthy: bool = True
    _battery_percent: int = -1
    _have_position: bool = False
    _have_attitude: bool = False
    _heartbeats: int = 0
    _position_time_s: float = -math.inf
    _position_boot_ms: int = -1
    _have_relative_alt: bool = False
    _relative_alt_boot_ms: int = -1
    frame: VehicleFrame = field(default_factory=VehicleFrame)
    frame_events: list[FrameEvent] = field(default_factory=list)
    """Messages of the frame tracker (origin set, moved or refused) for the bridge to log; it clears them."""

    def update(self, msg: Any, now_s: float) -> bool:
        """Take one decoded message (``get_type``, ``get_srcSystem`` and its fields)."""
        kind = msg.get_type()
        if kind not in TELEMETRY_TYPES:
            self.counters.other_types += 1
            return False
        if msg.get_srcSystem() != self.target_system:
            self.counters.wrong_system += 1
            return False
        if kind == "HEARTBEAT":
            if msg.type == 6 or msg.autopilot == 8:  # another GCS (MAV_TYPE_GCS / MAV_AUTOPILOT_INVALID)
                self.counters.other_types += 1
                return False
            self._base_mode, self._custom_mode = int(msg.base_mode), int(msg.custom_mode)
            self._system_status = int(msg.system_status)
            self._heartbeats += 1
        elif kind == "LOCAL_POSITION_NED":
            self._pos_ned = np.array([msg.x, msg.y, msg.z], dtype=np.float64)
            self._vel_ned = np.array([msg.vx, msg.vy, msg.vz], dtype=np.float64)
            self._have_position = True
            self._position_time_s = now_s
            self._position_boot_ms = int(msg.time_boot_ms)
            self._ground_height()
        elif kind == "ATTITUDE":
            self._rpy_ned = np.array([msg.roll, msg.pitch, msg.yaw], dtype=np.float64)
            self._rates_frd = np.array([msg.rollspeed, msg.pitchspeed, msg.yawspeed], dtype=np.float64)
            self._have_attitude = True
        elif kind == "GLOBAL_POSITION_INT":
            self._relative_alt_m = float(msg.relative_alt) / 1000.0
            self._have_relative_alt = True
            self._relative_alt_boot_ms = int(msg.time_boot_ms)
            self._ground_height()
        elif kind == "GPS_GLOBAL_ORIGIN":
            event = self.frame.on_origin(int(msg.latitude), int(msg.longitude))
            if event is not None:
                self.frame_events.append(event)
        elif kind == "SYS_STATUS":
            present = int(msg.onboard_control_sensors_enabled)
            self._healthy = (int(msg.onboard_control_sensors_health) & present) == present
            if int(msg.battery_remaining) >= 0:
                self._battery_percent = int(msg.battery_remaining)
        elif kind == "BATTERY_STATUS" and int(msg.battery_remaining) >= 0:
            self._battery_percent = int(msg.battery_remaining)
        self.counters.accepted += 1
        return True

    def _ground_height(self) -> None:
        # the local up at the instant of the height above home: ArduPilot sends the two messages from different
        # loop iterations (7-50 ms apart in the reference session), and pairing them as they come would put
        # climb speed x that skew into the offset; the local up is carried to that instant by its velocity
        if not (self._have_position and self._have_relative_alt):
            return
        skew_s = (self._relative_alt_boot_ms - self._position_boot_ms) / 1000.0
        if abs(skew_s) > PAIR_TOLERANCE_S:
            return
        local_up = -float(self._pos_ned[2]) - float(self._vel_ned[2]) * skew_s
        self.frame.on_ground_height(local_up, self._relative_alt_m, bool(self._base_mode & MAV_MODE_FLAG_SAFETY_ARMED))

    def forget_position(self) -> None:
        """Mark the position as unknown (after a link loss: it is stale)."""
        self._have_position = False

    def snapshot(self) -> VehicleSnapshot:
        """The current snapshot, converted to ENU/FLU."""
        battery_ok = self._battery_percent < 0 or self._battery_percent > LOW_BATTERY_PERCENT
        return VehicleSnapshot(
            position_m=self.frame.to_field(ned_to_enu(self._pos_ned)), velocity_mps=ned_to_enu(self._vel_ned),
            attitude_rad=euler_ned_to_enu(self._rpy_ned), body_rate_radps=frd_to_flu(self._rates_frd),
            relative_alt_m=self._relative_alt_m, armed=bool(self._base_mode & MAV_MODE_FLAG_SAFETY_ARMED),
            mode=mode_name(self.autopilot, self._base_mode, self._custom_mode) if self._heartbeats else "",
            base_mode=self._base_mode, custom_mode=self._custom_mode, system_status=self._system_status,
            healthy=self._healthy and battery_ok, battery_percent=self._battery_percent,
            have_position=self._have_position and self.frame.known, have_attitude=self._have_attitude,
            heartbeat_count=self._heartbeats, position_time_s=self._position_time_s,
            position_boot_ms=self._position_boot_ms,
        )

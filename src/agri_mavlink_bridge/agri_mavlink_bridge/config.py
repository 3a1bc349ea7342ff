"""Validated configuration of one bridge (the node builds it from its ROS parameters).

Defaults: MAVLink ids as a ground station (255/190, as the reference tlog), the
vehicle 1/1; 20 Hz setpoints (ArduPilot and PX4 both want >= 2 Hz, PX4 offboard
drops out below 2 Hz, we require >= 10 Hz); failsafe times from the issue
(command 0.5 s, HEARTBEAT 1.5 s); hover thrust 0.5 (normalised collective thrust at
hover: ArduPilot MOT_THST_HOVER-like); spray on servo 9 with 1900/1100 us PWM
(a typical pump/valve ESC channel on an agricultural frame). ``auto_start`` (simulated fleets only):
the bridge itself switches to GUIDED, arms, takes off and lands (:mod:`agri_mavlink_bridge.autostart`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from agri_common.errors import FieldError
from agri_common.field import GeoOrigin, optional_geo_origin
from agri_common.vehicle import VehicleParams
from agri_mavlink_bridge.errors import BridgeConfigError


class Autopilot(Enum):
    """Which MAVLink autopilot is on the other side."""

    ARDUPILOT = "ardupilot"
    PX4 = "px4"


class SetpointMode(Enum):
    """What the bridge streams: SET_ATTITUDE_TARGET or SET_POSITION_TARGET_LOCAL_NED."""

    ATTITUDE = "attitude"
    POSITION = "position"


class SprayActuator(Enum):
    """How the spray valve is worked: MAV_CMD_DO_SET_SERVO or MAV_CMD_DO_SET_RELAY."""

    SERVO = "servo"
    RELAY = "relay"


def _enum(cls: type[Enum], value: object, name: str) -> Enum:
    if isinstance(value, cls):
        return value
    try:
        return cls(str(value).lower())
    except ValueError:
        allowed = ", ".join(str(m.value) for m in cls)
        raise BridgeConfigError(f"{name}={value!r} is not one of: {allowed}") from None


@dataclass(frozen=True)
class BridgeConfig:
    """Everything one bridge needs (times in s, rates in Hz)."""

    connection_url: str = "udpout:127.0.0.1:14550"
    target_system: int = 1
    target_component: int = 1
    source_system: int = 255
    source_component: int = 190
    autopilot: Autopilot = Autopilot.ARDUPILOT
    setpoint_mode: SetpointMode = SetpointMode.POSITION
    setpoint_rate_hz: float = 50.0
    setpoint_lead_s: float = -1.0
    timesync_period_s: float = 1.0
    hover_thrust: float = 0.5
    mass_kg: float = VehicleParams().full_mass_kg
    spray_actuator: SprayActuator = SprayActuator.SERVO
    spray_channel: int = 9
    spray_pwm_on_us: int = 1900
    spray_pwm_off_us: int = 1100
    key_file: str = ""
    link_id: int = 0
    command_timeout_s: float = 0.5
    heartbeat_timeout_s: float = 1.5
    ack_timeout_s: float = 1.5
    connect_timeout_s: float = 5.0
    retry_min_s: float = 0.5
    retry_max_s: float = 8.0
    telemetry_rate_hz: float = 50.0
    guided_mode: str = "GUIDED"
    auto_start: bool = False
    field_origin_lat_deg: float = math.nan
    field_origin_lon_deg: float = math.nan
    """WGS84 origin of the field's ENU frame (the field file's ``origin``); NaN (default): the vehicle's local frame is
    the field frame (simulated vehicles). Set, the bridge moves positions by the vehicle's EKF origin
    (:mod:`agri_mavlink_bridge.vehicle_frame`)."""
    require_fence: bool = False
    """Stream no reference, and (``auto_start``) do not take off, until the vehicle holds the fence wanted for it
    (:meth:`agri_mavlink_bridge.bridge.Bridge.set_fence`): the node sets it with a ``fence_field_file``."""
    wait_for_fleet_start: bool = False
    """Stream no reference until the fleet's one start time (``/fleet/start``), once at the take-off
    height (``auto_start``: the autopilot's take-off; else the operator's, see :mod:`fleet_start`),
    so that every drone flies the formation's plan on the same clock."""

    def __post_init__(self) -> None:
        try:
            optional_geo_origin(self.field_origin_lat_deg, self.field_origin_lon_deg, "field_origin_lat/lon_deg")
        except FieldError as exc:
            raise BridgeConfigError(str(exc)) from exc
        object.__setattr__(self, "autopilot", _enum(Autopilot, self.autopilot, "autopilot"))
        object.__setattr__(self, "setpoint_mode", _enum(SetpointMode, self.setpoint_mode, "setpoint_mode"))
        object.__setattr__(self, "spray_actuator", _enum(SprayActuator, self.spray_actuator, "spray_actuator"))
        if not self.connection_url.strip():
            raise BridgeConfigError("connection_url is empty")
        for name in ("target_system", "source_system"):
            if not 1 <= int(getattr(self, name)) <= 255:
                raise BridgeConfigError(f"{name}={getattr(self, name)} must be in 1..255")
        for name in ("target_component", "source_component", "link_id"):
            if not 0 <= int(getattr(self, name)) <= 255:
                raise BridgeConfigError(f"{name}={getattr(self, name)} must be in 0..255")
        if not (math.isfinite(self.setpoint_rate_hz) and self.setpoint_rate_hz >= 10.0):
            raise BridgeConfigError(f"setpoint_rate_hz={self.setpoint_rate_hz} must be >= 10 Hz")
        if not (math.isfinite(self.setpoint_lead_s) and self.setpoint_lead_s <= 1.0):
            raise BridgeConfigError(f"setpoint_lead_s={self.setpoint_lead_s} must be <= 1 s (< 0: measured)")
        if not 0.05 <= self.hover_thrust <= 0.95:
            raise BridgeConfigError(f"hover_thrust={self.hover_thrust} must be in [0.05, 0.95]")
        if not (math.isfinite(self.mass_kg) and self.mass_kg > 0.0):
            raise BridgeConfigError(f"mass_kg={self.mass_kg} must be > 0")
        lowest = 1 if self.spray_actuator is SprayActuator.SERVO else 0
        if not lowest <= self.spray_channel <= 32:
            raise BridgeConfigError(
                f"spray_channel={self.spray_channel} must be in {lowest}..32 for a {self.spray_actuator.value}"
            )
        for name in ("spray_pwm_on_us", "spray_pwm_off_us"):
            if not 800 <= int(getattr(self, name)) <= 2200:
                raise BridgeConfigError(f"{name}={getattr(self, name)} must be a PWM width in 800..2200 us")
        positive = ("command_timeout_s", "heartbeat_timeout_s", "ack_timeout_s", "connect_timeout_s",
                    "retry_min_s", "retry_max_s", "telemetry_rate_hz", "timesync_period_s")
        for name in positive:
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value > 0.0):
                raise BridgeConfigError(f"{name}={value} must be > 0")
        if self.retry_max_s < self.retry_min_s:
            raise BridgeConfigError(f"retry_max_s={self.retry_max_s} < retry_min_s={self.retry_min_s}")
        if self.guided_mode == "GUIDED_NOGPS" and self.setpoint_mode is not SetpointMode.ATTITUDE:
            # ArduCopter's GUIDED_NOGPS runs only the angle controller: position targets (the reference
            # and the failsafe's hold alike) are ignored there
            raise BridgeConfigError("guided_mode=GUIDED_NOGPS takes only attitude targets: set setpoint_mode to "
                                    "attitude, or use GUIDED")
        if self.heartbeat_timeout_s <= 1.0:
            raise BridgeConfigError(
                f"heartbeat_timeout_s={self.heartbeat_timeout_s} must exceed the 1 s HEARTBEAT period"
            )

    @property
    def field_origin(self) -> GeoOrigin | None:
        """The field frame's WGS84 origin, or None (the vehicle's local frame is the field's)."""
        return optional_geo_origin(self.field_origin_lat_deg, self.field_origin_lon_deg)

    @property
    def setpoint_period_s(self) -> float:
        """Period of the setpoint stream (s)."""
        return 1.0 / self.setpoint_rate_hz

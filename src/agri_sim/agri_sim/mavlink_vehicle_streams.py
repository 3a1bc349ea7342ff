"""Telemetry streams of the simulated autopilot: requested rates and the messages themselves.

Rates are set per message by MAV_CMD_SET_MESSAGE_INTERVAL (param2 in us; 0 =
default, here off; -1 = off) or per group by REQUEST_DATA_STREAM (ArduPilot's
SRx groups: EXTENDED_STATUS 2 -> SYS_STATUS, BATTERY_STATUS; POSITION 6 ->
GLOBAL_POSITION_INT, LOCAL_POSITION_NED; EXTRA1 10 -> ATTITUDE; ALL 0 -> all).
No stream runs by default (the reference session saw no SRx defaults).

Gating as the reference ArduCopter: nothing before "ArduPilot Ready";
LOCAL_POSITION_NED only once the EKF has a position; GLOBAL_POSITION_INT
lat/lon zero until the origin is set; POSITION_TARGET_LOCAL_NED only while the
GUIDED position controller runs (not in attitude control, LAND or STABILIZE).
Frames: the sim state is ENU/FLU; messages are NED/FRD, converted with the
bridge's named constants.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pyproj import Geod

from agri_common.field import GeoOrigin
from agri_common.geojson import lla_to_enu
from agri_common.types import DroneStateCore, FloatArray
from agri_mavlink_bridge.frames import enu_to_ned, euler_enu_to_ned, flu_to_frd

MSG_SYS_STATUS = 1
MSG_ATTITUDE = 30
MSG_LOCAL_POSITION_NED = 32
MSG_GLOBAL_POSITION_INT = 33
MSG_POSITION_TARGET_LOCAL_NED = 85
MSG_BATTERY_STATUS = 147
STREAMABLE = (MSG_SYS_STATUS, MSG_ATTITUDE, MSG_LOCAL_POSITION_NED, MSG_GLOBAL_POSITION_INT,
              MSG_POSITION_TARGET_LOCAL_NED, MSG_BATTERY_STATUS)
DATA_STREAM_GROUPS: dict[int, tuple[int, ...]] = {
    0: STREAMABLE,
    2: (MSG_SYS_STATUS, MSG_BATTERY_STATUS),
    6: (MSG_GLOBAL_POSITION_INT, MSG_LOCAL_POSITION_NED),
    10: (MSG_ATTITUDE,),
}
MAX_RATE_HZ = 400.0
_GEOD = Geod(ellps="WGS84")


@dataclass(frozen=True)
class GeoHome:
    """Where the local origin (EKF origin) is: WGS84 degrees and AMSL metres (the tlog's home)."""

    lat_deg: float = 34.7512
    lon_deg: float = 113.6205
    alt_m: float = 100.0

    def to_global(self, position_enu_m: Any) -> tuple[float, float, float]:
        """(lat_deg, lon_deg, alt_amsl_m) of an ENU offset from home."""
        e, n, u = (float(v) for v in position_enu_m)
        dist = math.hypot(e, n)
        az = math.degrees(math.atan2(e, n))
        lon, lat, _ = _GEOD.fwd(self.lon_deg, self.lat_deg, az, dist)
        return float(lat), float(lon), self.alt_m + u


def ekf_origin_enu_m(geo: GeoHome, home_enu_m: Any) -> FloatArray:
    """Where an EKF origin set at ``home_enu_m`` lies (field ENU, m): ArduPilot keeps its origin as a Location of
    degE7 integers, so the origin is the home rounded to 1e-7 deg, and GPS_GLOBAL_ORIGIN tells it exactly."""
    lat, lon, _alt = geo.to_global(home_enu_m)
    lat_q, lon_q = round(lat * 1e7) * 1e-7, round(lon * 1e7) * 1e-7
    east, north = lla_to_enu(np.array([lon_q]), np.array([lat_q]), GeoOrigin(geo.lat_deg, geo.lon_deg))[0]
    return np.array([float(east), float(north), float(home_enu_m[2])])


@dataclass
class StreamScheduler:
    """Per-message intervals and next due times (vehicle seconds)."""

    interval_s: dict[int, float] = field(default_factory=dict)
    _next_s: dict[int, float] = field(default_factory=dict)

    def set_interval_us(self, msg_id: int, interval_us: float) -> bool:
        """MAV_CMD_SET_MESSAGE_INTERVAL semantics; False for a message we cannot stream."""
        if msg_id not in STREAMABLE:
            return False
        if interval_us <= 0:
            self.interval_s.pop(msg_id, None)
        else:
            self.interval_s[msg_id] = max(interval_us * 1e-6, 1.0 / MAX_RATE_HZ)
        self._next_s.pop(msg_id, None)
        return True

    def set_stream(self, stream_id: int, rate_hz: float, start: bool) -> None:
        """REQUEST_DATA_STREAM semantics for one group."""
        for msg_id in DATA_STREAM_GROUPS.get(stream_id, ()):
            self.set_interval_us(msg_id, 1e6 / rate_hz if start and rate_hz > 0 else -1)

    def due(self, now_s: float) -> list[int]:
        """Message ids due now (each advanced by its interval, no burst after a gap)."""
        out: list[int] = []
        for msg_id, period in self.interval_s.items():
            nxt = self._next_s.get(msg_id, now_s)
            if now_s >= nxt:
                out.append(msg_id)
                self._next_s[msg_id] = nxt + period if now_s - nxt < period else now_s + period
        return out


def time_boot_ms(now_s: float) -> int:
    """Vehicle time in ms, wrapped to uint32."""
    return int(now_s * 1000.0) & 0xFFFFFFFF


def encode_local_position(enc: Any, now_s: float, s: DroneStateCore, origin_enu_m: Any = None) -> Any:
    """LOCAL_POSITION_NED of the sim state, from the EKF origin at ``origin_enu_m`` (field ENU; None: the field's)."""
    pos = s.position_m if origin_enu_m is None else s.position_m - origin_enu_m
    p, v = enu_to_ned(pos), enu_to_ned(s.velocity_mps)
    return enc.local_position_ned_encode(time_boot_ms(now_s), *(float(x) for x in p), *(float(x) for x in v))


def encode_attitude(enc: Any, now_s: float, s: DroneStateCore) -> Any:
    """ATTITUDE (FRD w.r.t. NED, rad and rad/s)."""
    rpy, w = euler_enu_to_ned(s.attitude_rad), flu_to_frd(s.body_rate_radps)
    return enc.attitude_encode(time_boot_ms(now_s), *(float(x) for x in rpy), *(float(x) for x in w))


def encode_global_position(enc: Any, now_s: float, s: DroneStateCore, home: GeoHome | None,
                           home_offset_enu_m: Any) -> Any:
    """GLOBAL_POSITION_INT (zeros until the origin is set); heading in cdeg, 0..35999."""
    v = enu_to_ned(s.velocity_mps)
    hdg = round(math.degrees(euler_enu_to_ned(s.attitude_rad)[2]) * 100.0) % 36000
    rel_mm = round(1000.0 * float(s.position_m[2] - home_offset_enu_m[2]))
    if home is None:
        lat = lon = alt = 0
    else:
        la, lo, al = home.to_global(s.position_m)
        lat, lon, alt = round(la * 1e7), round(lo * 1e7), round(al * 1000.0)
    cms = np.clip(np.round(v * 100.0), -32768, 32767).astype(int)
    return enc.global_position_int_encode(time_boot_ms(now_s), lat, lon, alt, rel_mm, int(cms[0]), int(cms[1]),
                                          int(cms[2]), hdg)


def encode_sys_status(enc: Any, battery_percent: int) -> Any:
    """SYS_STATUS: gyro, accel, mag, baro, GPS, AHRS present, enabled and healthy; 50.4 V battery."""
    sensors = 0x1 | 0x2 | 0x4 | 0x8 | 0x20 | 0x200000
    return enc.sys_status_encode(sensors, sensors, sensors, 200, 50400, 1500, battery_percent, 0, 0, 0, 0, 0, 0)


def encode_battery_status(enc: Any, battery_percent: int) -> Any:
    """BATTERY_STATUS of a 12S smart battery (one cell voltage field used)."""
    cells = [4200] + [65535] * 9
    return enc.battery_status_encode(0, 0, 1, 2500, cells, 1500, -1, -1, battery_percent)

"""What the simulated ArduCopter sends of its own: the streamed telemetry and its EKF origin and home
(a mixin of :class:`agri_sim.mavlink_vehicle_autopilot.CopterAutopilot`)."""

from __future__ import annotations

from typing import Any

from agri_common.types import DroneStateCore, FloatArray
from agri_sim.mavlink_vehicle_command import CommandHandler
from agri_sim.mavlink_vehicle_config import EndpointConfig
from agri_sim.mavlink_vehicle_streams import (
    MSG_ATTITUDE,
    MSG_BATTERY_STATUS,
    MSG_GLOBAL_POSITION_INT,
    MSG_LOCAL_POSITION_NED,
    MSG_POSITION_TARGET_LOCAL_NED,
    MSG_SYS_STATUS,
    GeoHome,
    encode_attitude,
    encode_battery_status,
    encode_global_position,
    encode_local_position,
    encode_sys_status,
    time_boot_ms,
)


class AutopilotTelemetry:
    """The autopilot provides the attributes declared here."""

    config: EndpointConfig
    enc: Any
    geo_home: GeoHome
    home_enu_m: FloatArray
    local_origin_enu_m: FloatArray
    commands: CommandHandler

    def send(self, msg: Any) -> None:
        raise NotImplementedError

    def have_position(self, now_s: float) -> bool:
        raise NotImplementedError

    def _origin_global(self) -> tuple[int, int, int]:
        """(lat degE7, lon degE7, alt mm) of the EKF origin: the field origin, or (``ekf_origin_at_home``) home."""
        if self.config.ekf_origin_at_home:
            la, lo, al = self.geo_home.to_global(self.home_enu_m)
        else:
            h = self.geo_home
            la, lo, al = h.lat_deg, h.lon_deg, h.alt_m
        return round(la * 1e7), round(lo * 1e7), round(al * 1000)

    def origin_message(self, now_s: float) -> Any:
        """GPS_GLOBAL_ORIGIN (also the answer to MAV_CMD_REQUEST_MESSAGE 49)."""
        lat, lon, alt = self._origin_global()
        return self.enc.gps_global_origin_encode(lat, lon, alt, time_boot_ms(now_s) * 1000)

    def _send_home(self, now_s: float) -> None:
        lat, lon, alt = self._origin_global()
        q = [1.0, 0.0, 0.0, 0.0]
        self.send(self.enc.home_position_encode(lat, lon, alt, 0.0, 0.0, 0.0, q, 0.0, 0.0, 0.0,
                                                time_boot_ms(now_s) * 1000))
        self.send(self.origin_message(now_s))

    def _stream_message(self, msg_id: int, now_s: float, s: DroneStateCore) -> Any:
        if msg_id == MSG_ATTITUDE:
            return encode_attitude(self.enc, now_s, s)
        if msg_id == MSG_LOCAL_POSITION_NED:
            if not self.have_position(now_s):
                return None
            return encode_local_position(self.enc, now_s, s, self.local_origin_enu_m)
        if msg_id == MSG_GLOBAL_POSITION_INT:
            home = self.geo_home if now_s >= self.config.boot.home_s else None
            return encode_global_position(self.enc, now_s, s, home, self.home_enu_m)
        if msg_id == MSG_SYS_STATUS:
            return encode_sys_status(self.enc, self._battery_percent(s))
        if msg_id == MSG_BATTERY_STATUS:
            return encode_battery_status(self.enc, self._battery_percent(s))
        if msg_id == MSG_POSITION_TARGET_LOCAL_NED:
            return self.commands.position_target_echo(now_s)
        return None

    @staticmethod
    def _battery_percent(s: DroneStateCore) -> int:
        del s
        return 90

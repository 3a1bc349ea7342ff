"""One MAVLink 2 connection over pymavlink, with backoff, signing and counters.

:class:`MavLink` opens ``mavutil.mavlink_connection(url)`` (udpin/udpout/tcp/
serial), never raises on a failed open (it logs one clear error naming the URL
and retries with exponential backoff), reads without blocking and counts what it
could not use: malformed packets (bad CRC, bad prefix), bad or missing
signatures.
"""

from __future__ import annotations

import contextlib
import logging
import os
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from pymavlink import mavutil

from agri_mavlink_bridge.config import BridgeConfig
from agri_mavlink_bridge.errors import LinkError
from agri_mavlink_bridge.fence import MAV_FRAME_GLOBAL
from agri_mavlink_bridge.fence_upload import MissionCount, MissionItem
from agri_mavlink_bridge.setpoints import MAV_FRAME_LOCAL_NED, AttitudeTarget, CommandLong, PositionTarget
from agri_mavlink_bridge.signing import SigningKey, initial_timestamp, save_timestamp

LOG = logging.getLogger("agri_mavlink_bridge.link")
MAX_MESSAGES_PER_POLL = 500
MAV_TYPE_GCS = 6
MAV_AUTOPILOT_INVALID = 8


@dataclass
class LinkCounters:
    """Everything the link could not use, and what it sent."""

    received: int = 0
    malformed: int = 0
    bad_signature: int = 0
    open_failures: int = 0
    sent: int = 0


def use_mavlink2() -> None:
    """Make pymavlink frame MAVLink 2 from the first packet (its documented switch, ``MAVLINK20``).

    Without it a connection starts in MAVLink 1 and swaps its ``mav`` object when the first MAVLink 2
    packet arrives, which silently drops the signing set-up (the new object has no key).
    """
    if "MAVLINK20" not in os.environ:
        os.environ["MAVLINK20"] = "1"


class MavLink:
    """A MAVLink connection that reopens itself with backoff (all times monotonic s)."""

    def __init__(self, config: BridgeConfig, key: SigningKey | None = None) -> None:
        self.config = config
        self.key = key
        self.counters = LinkCounters()
        self._conn: Any = None
        self._next_open_s = 0.0
        self._backoff_s = config.retry_min_s
        self._last_ts_save_s = 0.0
        self._boot_s = time.monotonic()

    @property
    def is_open(self) -> bool:
        """A connection object exists (not that a vehicle answers)."""
        return self._conn is not None

    def fileno(self) -> int | None:
        """The open connection's file descriptor (None while closed): readable when bytes wait."""
        fd = getattr(self._conn, "fd", None)
        return fd if isinstance(fd, int) else None

    def ensure_open(self, now_s: float) -> bool:
        """Open the connection when due; False while closed (retrying with backoff)."""
        if self._conn is not None:
            return True
        if now_s < self._next_open_s:
            return False
        try:
            self._conn = self._open()
        except (OSError, ValueError, LinkError) as exc:
            self.counters.open_failures += 1
            LOG.error("cannot open MAVLink connection %s: %s; retrying in %.1f s",
                      self.config.connection_url, exc, self._backoff_s)
            self._next_open_s = now_s + self._backoff_s
            self._backoff_s = min(2.0 * self._backoff_s, self.config.retry_max_s)
            return False
        self._backoff_s = self.config.retry_min_s
        return True

    def _open(self) -> Any:
        c = self.config
        use_mavlink2()
        conn = mavutil.mavlink_connection(
            c.connection_url, source_system=c.source_system, source_component=c.source_component,
            dialect="ardupilotmega", retries=0, reconnect_delay=0.05, autoreconnect=False,
        )
        if conn is None:
            raise LinkError(f"unsupported connection URL {c.connection_url!r}")
        if self.key is not None:
            conn.setup_signing(self.key.secret, sign_outgoing=True, allow_unsigned_callback=None,
                               initial_timestamp=initial_timestamp(self.key, time.time()), link_id=c.link_id)
        return conn

    def reopen(self, now_s: float) -> None:
        """Close and schedule a reopen after the current backoff (no vehicle answered)."""
        self.close()
        self._next_open_s = now_s + self._backoff_s
        self._backoff_s = min(2.0 * self._backoff_s, self.config.retry_max_s)

    def messages(self) -> Iterator[Any]:
        """Decoded messages waiting now (non-blocking); malformed ones are counted and skipped."""
        if self._conn is None:
            return
        for _ in range(MAX_MESSAGES_PER_POLL):
            try:
                msg = self._conn.recv_msg()
            except (OSError, ValueError) as exc:
                LOG.warning("MAVLink receive error on %s: %s", self.config.connection_url, exc)
                self.counters.malformed += 1
                return
            if msg is None:
                return
            kind = msg.get_type()
            if kind == "BAD_DATA":
                reason = str(getattr(msg, "reason", ""))
                if "signature" in reason.lower():
                    self.counters.bad_signature += 1
                elif reason:
                    self.counters.malformed += 1
                continue
            self.counters.received += 1
            yield msg

    def time_boot_ms(self) -> int:
        """Milliseconds since this link object was made (for outgoing time_boot_ms)."""
        return int((time.monotonic() - self._boot_s) * 1000.0) & 0xFFFFFFFF

    def _mav(self) -> Any:
        if self._conn is None:
            raise LinkError(f"MAVLink connection {self.config.connection_url} is not open")
        return self._conn.mav

    def _send(self, msg: Any) -> None:
        if self._conn is None:
            return
        try:
            self._mav().send(msg)
            self.counters.sent += 1
        except OSError as exc:
            LOG.warning("MAVLink send failed on %s: %s", self.config.connection_url, exc)

    def send_heartbeat(self) -> None:
        """GCS HEARTBEAT (type GCS, autopilot invalid), as the reference ground station."""
        if self._conn is None:
            return  # closed (reopening with backoff): nothing to send on
        self._send(self._mav().heartbeat_encode(MAV_TYPE_GCS, MAV_AUTOPILOT_INVALID, 0, 0, 0))

    def request_param(self, name: str) -> None:
        """PARAM_REQUEST_READ of one parameter by name (the vehicle answers PARAM_VALUE)."""
        if self._conn is None:
            return  # closed (reopening with backoff): nothing to send on
        c = self.config
        self._send(self._mav().param_request_read_encode(c.target_system, c.target_component,
                                                          name.encode("ascii"), -1))

    def send_command(self, cmd: CommandLong, confirmation: int = 0) -> None:
        """COMMAND_LONG to the target."""
        if self._conn is None:
            return  # closed (reopening with backoff): nothing to send on
        c = self.config
        self._send(self._mav().command_long_encode(c.target_system, c.target_component, cmd.command,
                                                   confirmation, *cmd.params))

    def send_mission(self, out: MissionCount | MissionItem) -> None:
        """MISSION_COUNT or MISSION_ITEM_INT (frame GLOBAL, degE7) of a fence upload."""
        if self._conn is None:
            return  # closed (reopening with backoff): nothing to send on
        c, mav = self.config, self._mav()
        if isinstance(out, MissionCount):
            self._send(mav.mission_count_encode(c.target_system, c.target_component, out.count, out.mission_type))
            return
        it = out.item
        self._send(mav.mission_item_int_encode(c.target_system, c.target_component, out.seq, MAV_FRAME_GLOBAL,
                                               it.command, 0, 1, float(it.param1), 0.0, 0.0, 0.0, it.lat_e7,
                                               it.lon_e7, 0.0, out.mission_type))

    def send_set_mode(self, base_mode: int, custom_mode: int) -> None:
        """SET_MODE message (ArduPilot answers with a HEARTBEAT only)."""
        if self._conn is None:
            return  # closed (reopening with backoff): nothing to send on
        self._send(self._mav().set_mode_encode(self.config.target_system, base_mode, custom_mode))

    def send_setpoint(self, sp: PositionTarget | AttitudeTarget) -> None:
        """SET_POSITION_TARGET_LOCAL_NED or SET_ATTITUDE_TARGET."""
        if self._conn is None:
            return  # closed (reopening with backoff): nothing to send on
        c = self.config
        if isinstance(sp, PositionTarget):
            p, v, a = sp.position_ned_m, sp.velocity_ned_mps, sp.acceleration_ned_mps2
            msg = self._mav().set_position_target_local_ned_encode(
                self.time_boot_ms(), c.target_system, c.target_component, MAV_FRAME_LOCAL_NED, sp.type_mask,
                float(p[0]), float(p[1]), float(p[2]), float(v[0]), float(v[1]), float(v[2]),
                float(a[0]), float(a[1]), float(a[2]), float(sp.yaw_ned_rad), float(sp.yaw_rate_ned_radps),
            )
        else:
            q = [float(x) for x in sp.q_wxyz]
            msg = self._mav().set_attitude_target_encode(
                self.time_boot_ms(), c.target_system, c.target_component, sp.type_mask, q,
                0.0, 0.0, 0.0, float(sp.thrust),
            )
        self._send(msg)

    def send_timesync(self, ts1_ns: int) -> None:
        """TIMESYNC request (tc1 = 0, ts1 = our time in ns); the autopilot echoes ts1 in its reply."""
        if self._conn is None:
            return  # closed (reopening with backoff): nothing to send on
        self._send(self._mav().timesync_encode(0, int(ts1_ns)))

    def request_interval(self, msg_id: int, rate_hz: float) -> None:
        """MAV_CMD_SET_MESSAGE_INTERVAL (511): param1 message id, param2 interval in us."""
        self.send_command(CommandLong(511, (float(msg_id), 1e6 / rate_hz, 0, 0, 0, 0, 0)))

    def persist_signing(self, now_s: float, force: bool = False) -> None:
        """Save the signing timestamp every 10 s (and on close)."""
        if self.key is None or self._conn is None or not (force or now_s - self._last_ts_save_s >= 10.0):
            return
        self._last_ts_save_s = now_s
        try:
            save_timestamp(self.key, int(self._conn.mav.signing.timestamp))
        except OSError as exc:
            LOG.warning("cannot save the signing timestamp next to %s: %s", self.key.path, exc)

    def close(self) -> None:
        """Close the connection (saving the signing timestamp)."""
        if self._conn is None:
            return
        self.persist_signing(0.0, force=True)
        with contextlib.suppress(OSError):
            self._conn.close()
        self._conn = None

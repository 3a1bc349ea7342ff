"""The simulated ArduCopter's geofence: the fence upload (mission protocol, fence type) and the breach.

As ArduCopter 4.x (AC_Fence, AC_PolyFence_loader, GCS_MAVLINK mission protocol):

- MISSION_COUNT (mission type FENCE) starts an upload; the vehicle asks for each item in turn with
  MISSION_REQUEST_INT and answers MISSION_ACK ACCEPTED after the last, or INVALID for an item whose
  command it does not keep (inclusion polygon vertices 5001 and exclusion circles 5004 here), a
  polygon whose vertices disagree on their count, or a circle without a positive radius. A new
  MISSION_COUNT restarts the upload; an item out of sequence is asked for again.
- MAV_CMD_DO_FENCE_ENABLE param1 1 / 0 enables / disables it (ACCEPTED).
- While enabled, armed and flying, a position outside the inclusion polygon or inside an exclusion
  circle is a breach: "Fence Breach" and FENCE_ACTION 1 (RTL), once per breach.

Fence positions are degE7 in the field frame's WGS84 origin (the simulator's ``GeoHome``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from shapely.geometry import Polygon

from agri_common.field import GeoOrigin
from agri_common.geojson import lla_to_enu
from agri_common.types import FloatArray

if TYPE_CHECKING:
    from agri_sim.mavlink_vehicle_autopilot import CopterAutopilot

MAV_MISSION_TYPE_FENCE = 1
MAV_MISSION_ACCEPTED, MAV_MISSION_INVALID = 0, 5
CMD_FENCE_VERTEX_INCLUSION = 5001
CMD_FENCE_CIRCLE_EXCLUSION = 5004
CMD_DO_FENCE_ENABLE = 207


@dataclass
class VehicleFence:
    """One vehicle's fence: the upload in progress, the stored fence, enabled or not, the breach."""

    ap: CopterAutopilot
    enabled: bool = False
    polygon: Polygon | None = None
    circles: list[tuple[float, float, float]] = field(default_factory=list)
    """(east m, north m, radius m) in the field frame"""
    breached: bool = False
    breaches: int = 0
    refuse_enable: bool = False
    """Fault injection: DO_FENCE_ENABLE is answered FAILED and changes nothing (as ArduPilot refuses it
    with no fence type it can enforce)."""
    _expected: int = 0
    _received: list[Any] = field(default_factory=list)

    def _origin(self) -> GeoOrigin:
        h = self.ap.geo_home
        return GeoOrigin(h.lat_deg, h.lon_deg, h.alt_m)

    def _request(self, seq: int) -> None:
        sysid, compid = self.ap.gcs
        self.ap.send(self.ap.enc.mission_request_int_encode(sysid, compid, seq, MAV_MISSION_TYPE_FENCE))

    def _ack(self, result: int) -> None:
        sysid, compid = self.ap.gcs
        self.ap.send(self.ap.enc.mission_ack_encode(sysid, compid, result, MAV_MISSION_TYPE_FENCE))

    def on_count(self, msg: Any) -> None:
        """MISSION_COUNT of the fence type: start (or restart) an upload."""
        if int(msg.mission_type) != MAV_MISSION_TYPE_FENCE:
            return
        self.ap.gcs = (msg.get_srcSystem(), msg.get_srcComponent())
        self._expected, self._received = int(msg.count), []
        if self._expected == 0:
            self.polygon, self.circles = None, []
            self._ack(MAV_MISSION_ACCEPTED)
            return
        self._request(0)

    def on_item(self, msg: Any) -> None:
        """MISSION_ITEM_INT of the fence type: keep it if it is the next one, then ask for the next or ACK."""
        if int(msg.mission_type) != MAV_MISSION_TYPE_FENCE or not self._expected:
            return
        if int(msg.seq) != len(self._received):
            self._request(len(self._received))
            return
        self._received.append(msg)
        if len(self._received) < self._expected:
            self._request(len(self._received))
            return
        self._expected = 0
        self._ack(MAV_MISSION_ACCEPTED if self._store(self._received) else MAV_MISSION_INVALID)

    def _store(self, items: list[Any]) -> bool:
        vertices = [m for m in items if int(m.command) == CMD_FENCE_VERTEX_INCLUSION]
        circles = [m for m in items if int(m.command) == CMD_FENCE_CIRCLE_EXCLUSION]
        if len(vertices) + len(circles) != len(items) or any(float(c.param1) <= 0.0 for c in circles):
            return False
        if vertices and ({round(float(v.param1)) for v in vertices} != {len(vertices)} or len(vertices) < 3):
            return False
        origin = self._origin()

        def enu(ms: list[Any]) -> FloatArray:
            lat = np.array([m.x for m in ms], dtype=np.float64) * 1e-7
            lon = np.array([m.y for m in ms], dtype=np.float64) * 1e-7
            return lla_to_enu(lon, lat, origin)

        self.polygon = Polygon(enu(vertices)) if vertices else None
        self.circles = [(float(e), float(n), float(c.param1)) for (e, n), c in zip(enu(circles), circles,
                                                                                   strict=True)] if circles else []
        return self.polygon is None or self.polygon.is_valid

    def on_enable(self, param1: float) -> bool:
        """MAV_CMD_DO_FENCE_ENABLE; False when refused (:attr:`refuse_enable`)."""
        if self.refuse_enable:
            return False
        self.enabled = param1 >= 0.5
        self.breached = False
        return True

    def check(self, position_enu_m: FloatArray, flying: bool) -> bool:
        """True at the start of a breach (the autopilot then takes FENCE_ACTION)."""
        if not (self.enabled and flying):
            self.breached = False
            return False
        x, y = float(position_enu_m[0]), float(position_enu_m[1])
        outside = self.polygon is not None and not bool(shapely.contains_xy(self.polygon, x, y))
        inside_circle = any((x - e) ** 2 + (y - n) ** 2 < r * r for e, n, r in self.circles)
        now_breached = outside or inside_circle
        started = now_breached and not self.breached
        self.breached = now_breached
        if started:
            self.breaches += 1
        return started

"""Where a vehicle's local frame lies in the field's ENU frame (ROS-free).

A flight controller reports LOCAL_POSITION_NED from its own *EKF origin*, which it
sets where it first had GPS: on a real fleet, five different places. The ROS graph
plans and tracks in the field's ENU frame, whose WGS84 origin the field file states
(:class:`agri_common.field.GeoOrigin`). With that origin configured, the bridge
asks the vehicle for its origin (GPS_GLOBAL_ORIGIN) and moves every position between
the frames:

- horizontal: the EKF origin's east/north in the field frame
  (:func:`agri_common.geojson.lla_to_enu`, the exact local tangent plane);
- vertical: the field is flat and the vehicle's home lies on its ground (z = 0), so
  the field's up is the height above home, GLOBAL_POSITION_INT ``relative_alt``. The
  offset is taken from the local up and ``relative_alt`` while the vehicle is on the
  ground (disarmed) and kept through the flight, not from GPS altitudes, whose
  metres of error would put a drone flying 4 m over the crop into it.

``field = vehicle local ENU + offset_enu_m``. Without a field origin the frames are
one (the offset is zero and known): the simulated vehicles share the field's origin.
Until both parts are known, the position counts as unknown and the bridge does not
fly (no state, no setpoints from the reference).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from agri_common.field import GeoOrigin
from agri_common.geojson import lla_to_enu
from agri_common.types import FloatArray

MAX_ORIGIN_DISTANCE_M = 5000.0
"""An EKF origin farther than this from the field's origin (m) is refused as a misconfigured field origin
(a wrong field file, or lat/lon swapped): a fleet's vehicles boot beside their field."""


@dataclass(frozen=True)
class FrameEvent:
    """What the frame tracker has to say: a ``logging`` level and the text."""

    level: int
    text: str

    def __contains__(self, part: str) -> bool:
        return part in self.text


@dataclass
class VehicleFrame:
    """Tracks the offset between one vehicle's local frame and the field frame."""

    field_origin: GeoOrigin | None = None
    max_origin_distance_m: float = MAX_ORIGIN_DISTANCE_M
    offset_enu_m: FloatArray = field(default_factory=lambda: np.zeros(3))
    _horizontal: bool = False
    _vertical: bool = False
    ekf_origin_deg: tuple[float, float] | None = None
    """(lat, lon) of the vehicle's EKF origin, once reported."""

    def __post_init__(self) -> None:
        if self.field_origin is None:
            self._horizontal = self._vertical = True

    @property
    def known(self) -> bool:
        """Both the horizontal and the vertical offset are known."""
        return self._horizontal and self._vertical

    @property
    def needs_origin(self) -> bool:
        """The vehicle's EKF origin is still to be had (request GPS_GLOBAL_ORIGIN)."""
        return not self._horizontal

    def on_origin(self, lat_e7: int, lon_e7: int) -> FrameEvent | None:
        """GPS_GLOBAL_ORIGIN (degE7). Returns what to log when the offset is set (info), moves (warning) or the
        origin is refused (error)."""
        if self.field_origin is None:
            return None
        lat, lon = lat_e7 * 1e-7, lon_e7 * 1e-7
        if self.ekf_origin_deg == (lat, lon):
            return None
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0) or (lat_e7 == 0 and lon_e7 == 0):
            return FrameEvent(logging.ERROR, f"vehicle EKF origin {lat:.7f}, {lon:.7f} is not a position: ignored")
        east, north = (float(v) for v in lla_to_enu(np.array([lon]), np.array([lat]), self.field_origin)[0])
        distance = math.hypot(east, north)
        if not distance <= self.max_origin_distance_m:
            self._horizontal = False
            return FrameEvent(logging.ERROR, (
                f"vehicle EKF origin {lat:.7f}, {lon:.7f} is {distance:.0f} m from the field origin "
                f"{self.field_origin.lat_deg:.7f}, {self.field_origin.lon_deg:.7f} (more than "
                f"{self.max_origin_distance_m:.0f} m): wrong field origin? The bridge will not fly"))
        moved = self._horizontal
        self.ekf_origin_deg = (lat, lon)
        self.offset_enu_m = np.array([east, north, self.offset_enu_m[2]])
        self._horizontal = True
        what = "moved" if moved else "set"
        return FrameEvent(logging.WARNING if moved else logging.INFO,
                          f"vehicle EKF origin {what}: {east:+.2f} m east, {north:+.2f} m north of the field origin")

    def on_ground_height(self, local_up_m: float, relative_alt_m: float, armed: bool) -> None:
        """A local up (m) and the matching height above home (m): the vertical offset, taken while disarmed
        (on the ground) and the first time if the vehicle is already flying; kept while armed."""
        if self.field_origin is None or not (math.isfinite(local_up_m) and math.isfinite(relative_alt_m)):
            return
        if armed and self._vertical:
            return
        self.offset_enu_m = np.array([self.offset_enu_m[0], self.offset_enu_m[1], relative_alt_m - local_up_m])
        self._vertical = True

    def to_field(self, local_enu_m: FloatArray) -> FloatArray:
        """A vehicle-local ENU position (m) in the field frame."""
        return np.asarray(local_enu_m, dtype=np.float64) + self.offset_enu_m

    def to_vehicle(self, field_enu_m: FloatArray) -> FloatArray:
        """A field-frame ENU position (m) in the vehicle's local frame."""
        return np.asarray(field_enu_m, dtype=np.float64) - self.offset_enu_m

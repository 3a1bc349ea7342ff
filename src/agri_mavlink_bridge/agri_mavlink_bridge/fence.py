"""The flight controller's own geofence for one drone (ROS-free): what the bridge uploads.

The formation already keeps every planned sample inside the field plus its margins and outside
every keep-out; the fence is the independent layer under it, enforced by the autopilot itself
(ArduPilot FENCE_ACTION, PX4 GF_ACTION) if the ground station, the link or the bridge fails:

- one *inclusion polygon*: the convex hull of the field boundary and of the drone's whole planned
  ground track (home, transit, the turns outside the field, return), grown by
  ``inclusion_margin_m``;
- one *exclusion circle* per obstacle, of radius R0 + ``obstacle_margin_m``: inside the planner's
  keep-out (R0 + the field's margin), so a drone flying its plan, whose samples keep R0 + margin +
  the formation's tracking buffer, never touches it.

Items are MAVLink mission items of the fence mission type (MISSION_ITEM_INT, frame GLOBAL, degE7),
in the field file's WGS84 frame (:func:`agri_common.geojson.enu_to_lla`). :func:`fence_items` checks
that the drone's own plan clears its fence before anything is uploaded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import MultiPoint, Point, Polygon

from agri_common.field import Field, GeoOrigin
from agri_common.geojson import enu_to_lla
from agri_common.types import FloatArray
from agri_mavlink_bridge.errors import FenceError

MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION = 5001
MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION = 5004
MAV_MISSION_TYPE_FENCE = 1
MAV_FRAME_GLOBAL = 0
MAX_POLYGON_VERTICES = 60
"""More vertices than this are simplified away (ArduPilot keeps fences in a few hundred bytes of storage)."""


@dataclass(frozen=True)
class FenceConfig:
    """Margins of the fence (m)."""

    inclusion_margin_m: float = 10.0
    """How far the inclusion polygon lies outside the plan and the field: a drone off its plan by this much
    is already far outside anything the formation would fly (its tracking error is centimetres)."""
    obstacle_margin_m: float = 0.5
    """Exclusion radius beyond R0 (m): half of the default 1 m keep-out margin."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.inclusion_margin_m) and self.inclusion_margin_m > 0.0):
            raise FenceError(f"inclusion_margin_m must be > 0, got {self.inclusion_margin_m}")
        if not (math.isfinite(self.obstacle_margin_m) and self.obstacle_margin_m >= 0.0):
            raise FenceError(f"obstacle_margin_m must be >= 0, got {self.obstacle_margin_m}")


@dataclass(frozen=True)
class FenceItem:
    """One fence mission item: ``command`` (5001 vertex, 5004 circle), ``param1`` (vertex count or radius in m),
    the WGS84 position in degE7."""

    command: int
    param1: float
    lat_e7: int
    lon_e7: int


@dataclass(frozen=True)
class Fence:
    """A drone's fence in the field frame (for checks and plots) and as mission items."""

    inclusion_enu_m: FloatArray
    """(V, 2) vertices of the inclusion polygon, counter-clockwise, not closed (m)."""
    exclusions: tuple[tuple[float, float, float], ...]
    """(east m, north m, radius m) of each exclusion circle."""
    items: tuple[FenceItem, ...]


def _e7(origin: GeoOrigin, east_north_m: FloatArray) -> list[tuple[int, int]]:
    lonlat = enu_to_lla(np.asarray(east_north_m, dtype=np.float64).reshape(-1, 2), origin)
    return [(round(lat * 1e7), round(lon * 1e7)) for lon, lat in lonlat]


def fence_for(field: Field, origin: GeoOrigin, track_xy_m: FloatArray, config: FenceConfig | None = None,
              source: str = "fence") -> Fence:
    """The fence of a drone that flies the ground track ``track_xy_m`` ((N, 2) or (N, 3) field ENU, m).

    Raises :class:`FenceError` (naming ``source``) if the track leaves the inclusion polygon or enters an
    exclusion circle: a fence that would stop the drone on its own plan is not uploaded."""
    cfg = FenceConfig() if config is None else config
    track = np.asarray(track_xy_m, dtype=np.float64)
    if track.ndim != 2 or track.shape[0] < 1 or track.shape[1] < 2 or not np.all(np.isfinite(track[:, :2])):
        raise FenceError(f"{source}: the track must be a non-empty (N, 2) array of finite positions")
    xy = track[:, :2]
    boundary = np.asarray(field.boundary.exterior.coords, dtype=np.float64)[:, :2]
    hull = MultiPoint(np.vstack([boundary, xy])).convex_hull
    grown = hull.buffer(cfg.inclusion_margin_m, join_style="mitre")
    poly = grown if isinstance(grown, Polygon) else grown.convex_hull
    tolerance = 0.25
    while len(poly.exterior.coords) - 1 > MAX_POLYGON_VERTICES:
        poly = poly.simplify(tolerance, preserve_topology=True)
        tolerance *= 2.0
    ring = shapely.geometry.polygon.orient(poly, sign=1.0)
    vertices = np.asarray(ring.exterior.coords, dtype=np.float64)[:-1, :2]
    inside = shapely.contains_xy(ring, xy[:, 0], xy[:, 1])
    if not np.all(inside):
        k = int(np.argmin(inside))
        raise FenceError(f"{source}: planned sample {k} at ({xy[k, 0]:.1f}, {xy[k, 1]:.1f}) m is outside the fence")
    exclusions: list[tuple[float, float, float]] = []
    for ob in field.obstacles:
        cx, cy = (float(v) for v in ob.center_m)
        r = float(ob.radius_m) + cfg.obstacle_margin_m
        d = np.hypot(xy[:, 0] - cx, xy[:, 1] - cy)
        if float(d.min()) <= r:
            k = int(np.argmin(d))
            raise FenceError(f"{source}: planned sample {k} is {d[k]:.2f} m from obstacle {ob.name!r}, inside its "
                             f"exclusion radius {r:.2f} m")
        if not Point(cx, cy).within(ring):
            continue  # outside the inclusion polygon: the polygon already keeps the drone away
        exclusions.append((cx, cy, r))
    items = [FenceItem(MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, float(len(vertices)), lat, lon)
             for lat, lon in _e7(origin, vertices)]
    if exclusions:
        centres = _e7(origin, np.array([(e, n) for e, n, _r in exclusions]))
        items += [FenceItem(MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, r, lat, lon)
                  for (lat, lon), (_e, _n, r) in zip(centres, exclusions, strict=True)]
    return Fence(vertices, tuple(exclusions), tuple(items))

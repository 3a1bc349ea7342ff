"""The field model: boundary, circular obstacles, no-spray zones (local ENU, m).

Two file formats load into a :class:`Field`:

- YAML in local ENU metres::

      name: paper-simulation
      keepout_margin_m: 1.0
      boundary: [[0, 0], [150, 0], [150, 90], [0, 90]]   # ring, implicitly closed
      obstacles:
        - {name: tree, center: [20, 3], radius_m: 3.0}
      no_spray_zones: [[[10, 10], [20, 10], [20, 20]]]   # optional

- GeoJSON (WGS84 lon/lat) FeatureCollection: one Polygon feature with
  ``"role": "boundary"``, Point features with ``"role": "obstacle"``,
  ``"radius_m"`` and ``"name"``, optional Polygon features with
  ``"role": "no_spray"``. It is converted to local ENU at a stated origin
  (default: the boundary's first vertex); see :mod:`agri_common.geojson`.

Every problem raises :class:`FieldError` naming the file and the problem: a file that
does not parse, an open (GeoJSON) or self-intersecting boundary or one with fewer than
3 vertices, NaN or inf, a zero or negative radius, an obstacle wholly outside the
field, overlapping keep-outs that close the field. YAML rings are implicitly closed
(a repeated first vertex is accepted); GeoJSON rings must be closed, as RFC 7946 says.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from shapely.geometry import Point, Polygon
from shapely.ops import unary_union
from shapely.validation import explain_validity

from agri_common.errors import FieldError
from agri_common.types import FloatArray

DEFAULT_KEEPOUT_MARGIN_M = 1.0
"""Clearance every drone keeps beyond an obstacle's physical radius R0 (m)."""

MIN_FIELD_PART_M2 = 1.0
"""Parts of the field cut off by keep-outs smaller than this are ignored (m^2)."""


@dataclass(frozen=True)
class Obstacle:
    """A vertical cylinder obstacle: centre (ENU x, y in m) and radius R0 (m)."""

    name: str
    center_m: tuple[float, float]
    radius_m: float

    def __post_init__(self) -> None:
        cx, cy = (float(v) for v in self.center_m)
        if not (math.isfinite(cx) and math.isfinite(cy)):
            raise FieldError(f"obstacle {self.name!r}: centre is not finite")
        if not (math.isfinite(self.radius_m) and self.radius_m > 0):
            raise FieldError(f"obstacle {self.name!r}: radius_m must be > 0, got {self.radius_m}")
        object.__setattr__(self, "center_m", (cx, cy))
        object.__setattr__(self, "radius_m", float(self.radius_m))

    @property
    def center(self) -> FloatArray:
        """Centre as a (2,) array (m)."""
        return np.asarray(self.center_m, dtype=np.float64)

    def keepout_radius_m(self, margin_m: float) -> float:
        """R0 plus the safety margin (m)."""
        return self.radius_m + margin_m


@dataclass(frozen=True)
class GeoOrigin:
    """WGS84 origin of the local ENU frame."""

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0


def optional_geo_origin(lat_deg: float, lon_deg: float, what: str = "field origin") -> GeoOrigin | None:
    """A WGS84 origin from a latitude and longitude parameter pair (deg), None when both are NaN (unset).

    Raises :class:`FieldError` when only one is set or either is outside WGS84's ranges."""
    lat, lon = float(lat_deg), float(lon_deg)
    if math.isnan(lat) and math.isnan(lon):
        return None
    if math.isnan(lat) or math.isnan(lon):
        raise FieldError(f"{what}: latitude and longitude must be set together")
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise FieldError(f"{what} {lat}, {lon} is not a WGS84 latitude, longitude in degrees")
    return GeoOrigin(lat, lon)


@dataclass(frozen=True)
class Field:
    """A field to spray, in a local ENU frame (m)."""

    boundary: Polygon
    obstacles: tuple[Obstacle, ...] = ()
    no_spray_zones: tuple[Polygon, ...] = ()
    keepout_margin_m: float = DEFAULT_KEEPOUT_MARGIN_M
    name: str = "field"
    origin: GeoOrigin | None = None
    source: str = field(default="<memory>", compare=False)

    def __post_init__(self) -> None:
        src = self.source
        if not (math.isfinite(self.keepout_margin_m) and self.keepout_margin_m >= 0):
            raise FieldError(f"{src}: keepout_margin_m must be >= 0, got {self.keepout_margin_m}")
        coords = np.asarray(self.boundary.exterior.coords)
        if len(coords) < 4:  # shapely repeats the first vertex at the end
            raise FieldError(f"{src}: boundary needs at least 3 vertices")
        if not np.all(np.isfinite(coords)):
            raise FieldError(f"{src}: boundary has NaN or inf coordinates")
        if not self.boundary.is_valid:
            raise FieldError(f"{src}: boundary is not a simple polygon ({explain_validity(self.boundary)})")
        if self.boundary.area <= 0:
            raise FieldError(f"{src}: boundary has zero area")
        for ob in self.obstacles:
            if not Point(ob.center_m).buffer(ob.radius_m).intersects(self.boundary):
                raise FieldError(f"{src}: obstacle {ob.name!r} lies wholly outside the field")
        for i, zone in enumerate(self.no_spray_zones):
            if not zone.is_valid or zone.area <= 0:
                raise FieldError(f"{src}: no-spray zone {i} is not a simple polygon")
        self._check_keepouts_leave_field_open()

    def _check_keepouts_leave_field_open(self) -> None:
        """Overlapping keep-outs must not cover the field or cut it into separate parts.

        Keep-outs are grouped by overlap; a group of two or more whose union covers the
        field, or splits it into parts of more than ``MIN_FIELD_PART_M2`` each, is an error
        naming the obstacles. (A single disc that clips a corner is allowed.)
        """
        discs = self.keepout_polygons()
        if not discs:
            return
        groups = unary_union(discs)
        for group in getattr(groups, "geoms", [groups]):
            members = [ob.name for ob, disc in zip(self.obstacles, discs, strict=True) if disc.intersects(group)]
            free = self.boundary.difference(group)
            parts = [g for g in getattr(free, "geoms", [free]) if g.area > MIN_FIELD_PART_M2]
            if not parts:
                raise FieldError(f"{self.source}: the keep-outs of {members} cover the whole field")
            if len(members) >= 2 and len(parts) > 1:
                raise FieldError(
                    f"{self.source}: the keep-outs of {members} overlap and close the field into "
                    f"{len(parts)} separate parts"
                )

    @property
    def area_m2(self) -> float:
        """Whole field area, the denominator of the paper's percentages (m^2)."""
        return float(self.boundary.area)

    @property
    def bounds_m(self) -> tuple[float, float, float, float]:
        """(min_x, min_y, max_x, max_y) of the boundary (m)."""
        b = self.boundary.bounds
        return (float(b[0]), float(b[1]), float(b[2]), float(b[3]))

    def keepout_radius_m(self, obstacle: Obstacle) -> float:
        """Keep-out radius of ``obstacle``: R0 plus this field's margin (m)."""
        return obstacle.keepout_radius_m(self.keepout_margin_m)

    def keepout_polygons(self, extra_margin_m: float = 0.0, resolution: int = 64) -> list[Polygon]:
        """Keep-out discs as polygons (R0 + margin + extra_margin_m)."""
        return [
            Point(ob.center_m).buffer(self.keepout_radius_m(ob) + extra_margin_m, resolution)
            for ob in self.obstacles
        ]

    def clearance_m(self, xy_m: FloatArray) -> FloatArray:
        """Signed distance of points (..., 2) to the nearest keep-out surface (m).

        Negative inside a keep-out; +inf when the field has no obstacles.
        """
        pts = np.asarray(xy_m, dtype=np.float64)
        best = np.full(pts.shape[:-1], np.inf)
        for ob in self.obstacles:
            d = np.linalg.norm(pts - ob.center, axis=-1) - self.keepout_radius_m(ob)
            best = np.minimum(best, d)
        return best


def _finite_xy(values: Any, what: str, src: str) -> list[tuple[float, float]]:
    try:
        pts = [(float(p[0]), float(p[1])) for p in values]
    except (TypeError, ValueError, IndexError, KeyError) as exc:
        raise FieldError(f"{src}: {what} must be a list of [x, y] pairs") from exc
    if not all(math.isfinite(x) and math.isfinite(y) for x, y in pts):
        raise FieldError(f"{src}: {what} has NaN or inf coordinates")
    return pts


def _ring(pts: Sequence[tuple[float, float]], what: str, src: str, require_closed: bool) -> Polygon:
    pts = list(pts)
    closed = len(pts) >= 2 and pts[0] == pts[-1]
    if require_closed and not closed:
        raise FieldError(f"{src}: {what} ring is open (first vertex != last vertex)")
    if closed:
        pts = pts[:-1]
    if len(pts) < 3:
        raise FieldError(f"{src}: {what} needs at least 3 vertices, got {len(pts)}")
    poly = Polygon(pts)
    if not poly.is_valid:
        raise FieldError(f"{src}: {what} is not a simple polygon ({explain_validity(poly)})")
    return poly


def field_from_dict(data: Any, source: str = "<memory>") -> Field:
    """Build a :class:`Field` from the YAML schema (local ENU metres)."""
    if not isinstance(data, dict):
        raise FieldError(f"{source}: top level must be a mapping")
    known = {"name", "keepout_margin_m", "boundary", "obstacles", "no_spray_zones", "origin"}
    unknown = set(data) - known
    if unknown:
        raise FieldError(f"{source}: unknown key(s) {sorted(unknown)}")
    if "boundary" not in data:
        raise FieldError(f"{source}: missing 'boundary'")
    boundary = _ring(_finite_xy(data["boundary"], "boundary", source), "boundary", source, False)
    obstacles = []
    for i, ob in enumerate(data.get("obstacles") or []):
        if not isinstance(ob, dict) or "center" not in ob or "radius_m" not in ob:
            raise FieldError(f"{source}: obstacle {i} needs 'center' and 'radius_m'")
        (c,) = _finite_xy([ob["center"]], f"obstacle {i} centre", source)
        try:
            radius = float(ob["radius_m"])
        except (TypeError, ValueError) as exc:
            raise FieldError(f"{source}: obstacle {i} radius_m is not a number") from exc
        try:
            obstacles.append(Obstacle(str(ob.get("name", f"obstacle_{i}")), c, radius))
        except FieldError as exc:
            raise FieldError(f"{source}: {exc}") from exc
    zones = tuple(
        _ring(_finite_xy(z, f"no-spray zone {i}", source), f"no-spray zone {i}", source, False)
        for i, z in enumerate(data.get("no_spray_zones") or [])
    )
    origin = None
    if data.get("origin") is not None:
        o = data["origin"]
        try:
            origin = GeoOrigin(float(o["lat_deg"]), float(o["lon_deg"]), float(o.get("alt_m", 0.0)))
        except (TypeError, ValueError, KeyError) as exc:
            raise FieldError(f"{source}: origin needs lat_deg and lon_deg") from exc
    try:
        margin = float(data.get("keepout_margin_m", DEFAULT_KEEPOUT_MARGIN_M))
    except (TypeError, ValueError) as exc:
        raise FieldError(f"{source}: keepout_margin_m is not a number") from exc
    return Field(
        boundary=boundary, obstacles=tuple(obstacles), no_spray_zones=zones,
        keepout_margin_m=margin, name=str(data.get("name", Path(source).stem)),
        origin=origin, source=source,
    )


def load_field(path: str | Path, origin: GeoOrigin | None = None) -> Field:
    """Load a field file: ``.yaml``/``.yml`` (local metres) or ``.geojson``/``.json`` (WGS84)."""
    p = Path(path)
    src = str(p)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise FieldError(f"{src}: cannot read ({exc.strerror})") from exc
    suffix = p.suffix.lower()
    if suffix in (".geojson", ".json"):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise FieldError(f"{src}: not valid JSON ({exc.msg} at line {exc.lineno})") from exc
        from agri_common.geojson import field_from_geojson

        return field_from_geojson(data, source=src, origin=origin)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or type(exc).__name__
        raise FieldError(f"{src}: not valid YAML ({problem}{where})") from exc
    return field_from_dict(data, source=src)

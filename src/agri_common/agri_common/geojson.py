"""GeoJSON (WGS84) field loader, converted to a local ENU frame.

Conversion: exact local tangent plane. Each WGS84 (lat, lon, h) point is turned
into Earth-centred Earth-fixed coordinates by pyproj (EPSG:4979 -> EPSG:4978,
the WGS84 ellipsoid), and the ECEF offset from the origin is rotated into the
origin's East-North-Up axes. Obstacle radii are in metres and are not projected.
Heights default to the origin's altitude, so the field lies in the z = 0 plane
up to the Earth's curvature (a few mm over a 150 m field), which is dropped.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pyproj import Transformer

from agri_common.errors import FieldError
from agri_common.field import DEFAULT_KEEPOUT_MARGIN_M, Field, GeoOrigin, Obstacle, _ring
from agri_common.types import FloatArray

_TO_ECEF = Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)


def enu_to_lla(east_north_m: FloatArray, origin: GeoOrigin) -> FloatArray:
    """(N, 2) local east/north (m, on the origin's height) to (N, 2) lon/lat (deg).

    The inverse of :func:`lla_to_enu`, by Newton iteration on it (converges to well
    under a millimetre in three steps over a field).
    """
    target = np.asarray(east_north_m, dtype=np.float64).reshape(-1, 2)
    m_per_deg_lat = 111_320.0
    m_per_deg_lon = m_per_deg_lat * math.cos(math.radians(origin.lat_deg))
    lonlat = np.column_stack([
        origin.lon_deg + target[:, 0] / m_per_deg_lon, origin.lat_deg + target[:, 1] / m_per_deg_lat
    ])
    for _ in range(4):
        err = target - lla_to_enu(lonlat[:, 0], lonlat[:, 1], origin)
        lonlat = lonlat + np.column_stack([err[:, 0] / m_per_deg_lon, err[:, 1] / m_per_deg_lat])
    return lonlat


def lla_to_enu(lon_deg: FloatArray, lat_deg: FloatArray, origin: GeoOrigin) -> FloatArray:
    """(N,) lon/lat in degrees to (N, 2) local east/north in metres at ``origin``."""
    lon = np.asarray(lon_deg, dtype=np.float64)
    lat = np.asarray(lat_deg, dtype=np.float64)
    h = np.full_like(lon, origin.alt_m)
    x, y, z = _TO_ECEF.transform(lon, lat, h)
    x0, y0, z0 = _TO_ECEF.transform(origin.lon_deg, origin.lat_deg, origin.alt_m)
    d = np.stack([np.asarray(x) - x0, np.asarray(y) - y0, np.asarray(z) - z0], axis=-1)
    slat, clat = math.sin(math.radians(origin.lat_deg)), math.cos(math.radians(origin.lat_deg))
    slon, clon = math.sin(math.radians(origin.lon_deg)), math.cos(math.radians(origin.lon_deg))
    east = -slon * d[:, 0] + clon * d[:, 1]
    north = -slat * clon * d[:, 0] - slat * slon * d[:, 1] + clat * d[:, 2]
    return np.stack([east, north], axis=-1)


def _lonlat(coords: Any, what: str, src: str) -> FloatArray:
    try:
        arr = np.asarray([[float(c[0]), float(c[1])] for c in coords], dtype=np.float64)
    except (TypeError, ValueError, IndexError) as exc:
        raise FieldError(f"{src}: {what} coordinates must be [lon, lat] pairs") from exc
    if arr.size == 0 or not np.all(np.isfinite(arr)):
        raise FieldError(f"{src}: {what} has NaN, inf or no coordinates")
    if np.any(np.abs(arr[:, 1]) > 90) or np.any(np.abs(arr[:, 0]) > 180):
        raise FieldError(f"{src}: {what} has coordinates outside lon/lat range")
    return arr


def field_from_geojson(data: Any, source: str = "<memory>", origin: GeoOrigin | None = None) -> Field:
    """Build a :class:`Field` from a GeoJSON FeatureCollection (see :mod:`agri_common.field`)."""
    if not isinstance(data, dict) or data.get("type") != "FeatureCollection":
        raise FieldError(f"{source}: GeoJSON top level must be a FeatureCollection")
    features = data.get("features")
    if not isinstance(features, list):
        raise FieldError(f"{source}: FeatureCollection has no 'features' list")
    boundaries, obstacles_raw, zones_raw = [], [], []
    for i, feat in enumerate(features):
        if not isinstance(feat, dict):
            raise FieldError(f"{source}: feature {i} is not an object")
        props = feat.get("properties") or {}
        geom = feat.get("geometry") or {}
        if not isinstance(props, dict) or not isinstance(geom, dict):
            raise FieldError(f"{source}: feature {i} has malformed 'properties' or 'geometry'")
        role = props.get("role")
        gtype = geom.get("type")
        if role == "boundary" and gtype == "Polygon":
            boundaries.append(geom.get("coordinates"))
        elif role == "obstacle" and gtype == "Point":
            obstacles_raw.append((i, props, geom.get("coordinates")))
        elif role == "no_spray" and gtype == "Polygon":
            zones_raw.append(geom.get("coordinates"))
        elif role in ("boundary", "obstacle", "no_spray"):
            raise FieldError(f"{source}: feature {i} with role {role!r} has geometry type {gtype!r}")
    if len(boundaries) != 1:
        raise FieldError(f"{source}: need exactly one Polygon with role 'boundary', found {len(boundaries)}")
    rings = boundaries[0]
    if not isinstance(rings, list) or not rings:
        raise FieldError(f"{source}: boundary polygon has no rings")
    outer = _lonlat(rings[0], "boundary", source)
    if origin is None:
        origin = GeoOrigin(lat_deg=float(outer[0, 1]), lon_deg=float(outer[0, 0]), alt_m=0.0)
    outer_enu = lla_to_enu(outer[:, 0], outer[:, 1], origin)
    boundary = _ring([tuple(p) for p in outer_enu.tolist()], "boundary", source, require_closed=True)
    obstacles = []
    for i, props, coords in obstacles_raw:
        ll = _lonlat([coords], f"obstacle feature {i}", source)
        (c,) = lla_to_enu(ll[:, 0], ll[:, 1], origin).tolist()
        try:
            radius = float(props["radius_m"])
        except (KeyError, TypeError, ValueError) as exc:
            raise FieldError(f"{source}: obstacle feature {i} needs a numeric 'radius_m'") from exc
        try:
            obstacles.append(Obstacle(str(props.get("name", f"obstacle_{i}")), (c[0], c[1]), radius))
        except FieldError as exc:
            raise FieldError(f"{source}: {exc}") from exc
    zones = []
    for k, z in enumerate(zones_raw):
        if not isinstance(z, list) or not z:
            raise FieldError(f"{source}: no-spray zone {k} has no rings")
        ll = _lonlat(z[0], f"no-spray zone {k}", source)
        enu = lla_to_enu(ll[:, 0], ll[:, 1], origin)
        zones.append(_ring([tuple(p) for p in enu.tolist()], f"no-spray zone {k}", source, require_closed=True))
    raw_props = data.get("properties")
    top_props: dict[str, Any] = raw_props if isinstance(raw_props, dict) else {}
    margin = data.get("keepout_margin_m", top_props.get("keepout_margin_m", DEFAULT_KEEPOUT_MARGIN_M))
    try:
        margin_m = float(margin)
    except (TypeError, ValueError) as exc:
        raise FieldError(f"{source}: keepout_margin_m is not a number") from exc
    name = data.get("name", top_props.get("name", source))
    return Field(
        boundary=boundary, obstacles=tuple(obstacles), no_spray_zones=tuple(zones),
        keepout_margin_m=margin_m, name=str(name), origin=origin, source=source,
    )

"""The guarantees, checked on sampled positions: keep-out clearance, separation, field.

Every function takes positions (n, M, 3) or (n, M, 2) of n drones at M equal times.
A tolerance of 1 um absorbs floating-point rounding of positions computed exactly
on a constraint (a detour touching the keep-out surface, two drones exactly at the
minimum separation). The arithmetic is plain element-wise numpy on x and y (no
``linalg.norm`` reductions, no point-by-point geometry calls for convex regions):
the checks run on every sample of every plan.
"""

from __future__ import annotations

import itertools
import weakref

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from agri_common.field import Field
from agri_common.types import BoolArray, FloatArray
from agri_formation.check_kernels import (
    clearance_min_kernel,
    inside_convex_kernel,
    separation_min_kernel,
)

TOLERANCE_M = 1e-6


_CACHE_SIZE = 64
_REGIONS: dict[tuple[int, float], tuple[weakref.ref[Field], Polygon]] = {}
_RINGS: dict[int, tuple[weakref.ref[Polygon], tuple[FloatArray, FloatArray] | None]] = {}


def field_region(field: Field, margin_m: float | None) -> Polygon:
    """The field plus margin: the boundary grown by the margin with mitred corners.

    Fields are immutable, so the region is kept per field object (while it lives) and margin:
    every fan-out of a field asks for the same two."""
    m = field.keepout_margin_m if margin_m is None else margin_m
    if m <= 0.0:
        return field.boundary
    key = (id(field), float(m))
    known = _REGIONS.get(key)
    if known is not None and known[0]() is field:
        return known[1]
    grown = field.boundary.buffer(m, join_style="mitre")
    region = grown if isinstance(grown, Polygon) else field.boundary
    if len(_REGIONS) >= _CACHE_SIZE:
        _REGIONS.clear()
    _REGIONS[key] = (weakref.ref(field), region)
    return region


def convex_ring(region: Polygon) -> tuple[FloatArray, FloatArray] | None:
    """The counter-clockwise ring of a convex region without holes and, per edge, the
    slack ``TOLERANCE_M * length`` of its half-plane test; None for any other region.

    Kept per region object (geometries are immutable) while it lives; the arrays are shared, so
    callers only read them."""
    known = _RINGS.get(id(region))
    if known is not None and known[0]() is region:
        return known[1]
    hull = region.convex_hull
    out: tuple[FloatArray, FloatArray] | None = None
    if not (region.interiors or not isinstance(hull, Polygon) or hull.area - region.area > 1e-9 * max(hull.area, 1.0)):
        ring = np.ascontiguousarray(orient(hull, 1.0).exterior.coords, dtype=np.float64)  # inside is on the left
        d = np.diff(ring, axis=0)
        out = ring, TOLERANCE_M * np.hypot(d[:, 0], d[:, 1])
    if len(_RINGS) >= _CACHE_SIZE:
        _RINGS.clear()
    _RINGS[id(region)] = (weakref.ref(region), out)
    return out


def contains_xy(region: Polygon, x: FloatArray, y: FloatArray) -> BoolArray:
    """Points inside ``region`` or within ``TOLERANCE_M`` of its edge.

    A convex region without holes (the paper's fields) is tested edge by edge
    (half-planes, element-wise); any other goes to ``shapely.contains_xy`` on the
    region grown by the tolerance.
    """
    convex = convex_ring(region)
    if convex is None:
        return np.asarray(shapely.contains_xy(region.buffer(TOLERANCE_M), x, y))
    ring, slack = convex
    inside = np.ones(np.shape(x), dtype=np.bool_)
    for e, ((ax, ay), (bx, by)) in enumerate(itertools.pairwise(ring)):
        if slack[e] > 0.0:
            inside &= (bx - ax) * (y - ay) - (by - ay) * (x - ax) >= -slack[e]
    return inside


def keepout_clearance_m(field: Field, positions_m: FloatArray) -> FloatArray:
    """(n, M) distance of each sample to the nearest keep-out surface, R0 + margin (m).

    The values of :meth:`agri_common.field.Field.clearance_m`, computed on x and y
    directly (about 8x faster on the 5 x 21k samples of a plan).
    """
    x, y = positions_m[..., 0], positions_m[..., 1]
    best = np.full(x.shape, np.inf)
    for ob in field.obstacles:
        cx, cy = ob.center_m
        best = np.minimum(best, np.sqrt((x - cx) ** 2 + (y - cy) ** 2) - field.keepout_radius_m(ob))
    return best


def _keepouts(field: Field) -> tuple[FloatArray, FloatArray]:
    centers = np.array([ob.center_m for ob in field.obstacles], dtype=np.float64).reshape(-1, 2)
    radii = np.array([field.keepout_radius_m(ob) for ob in field.obstacles], dtype=np.float64)
    return centers, radii


def min_clearance_m(field: Field, positions_m: FloatArray) -> float:
    """Smallest distance of any sample to any keep-out surface (R0 + margin) (m); inf without obstacles."""
    if not field.obstacles or positions_m.size == 0:
        return float("inf")
    return float(clearance_min_kernel(np.ascontiguousarray(positions_m, dtype=np.float64), *_keepouts(field))[0])


def pairwise_min_distance_m(positions_m: FloatArray) -> FloatArray:
    """(M,) smallest distance between any two drones at each sample (m); inf for one drone."""
    n, m = positions_m.shape[0], positions_m.shape[1]
    best2 = np.full(m, np.inf)
    for i in range(n):
        for j in range(i + 1, n):
            d2 = (positions_m[i, :, 0] - positions_m[j, :, 0]) ** 2
            for c in range(1, positions_m.shape[-1]):
                d2 += (positions_m[i, :, c] - positions_m[j, :, c]) ** 2
            best2 = np.minimum(best2, d2)
    out: FloatArray = np.sqrt(best2)
    return out


def min_separation_m(positions_m: FloatArray) -> float:
    """Smallest distance between any two drones at equal time (m)."""
    if positions_m.shape[0] < 2 or positions_m.shape[1] == 0:
        return float("inf")
    return float(separation_min_kernel(np.ascontiguousarray(positions_m, dtype=np.float64))[0])


def max_field_excess_m(region: Polygon, positions_m: FloatArray, sel: BoolArray | None = None) -> float:
    """Largest distance by which a sample (of the samples ``sel`` when given) lies outside
    ``region`` (m); 0 when all are inside."""
    convex = convex_ring(region)
    if convex is not None and positions_m.shape[1] > 0:
        n, m = positions_m.shape[:2]
        chosen = np.ones(m, dtype=np.bool_) if sel is None else np.asarray(sel, dtype=np.bool_)
        return _convex_excess_m(region, convex, positions_m, np.broadcast_to(chosen, (n, m)))
    xy = (positions_m if sel is None else positions_m[:, sel])[..., :2].reshape(-1, 2)
    if xy.shape[0] == 0:
        return 0.0
    ok = contains_xy(region, xy[:, 0], xy[:, 1])
    if np.all(ok):
        return 0.0
    return float(np.max(shapely.distance(region, shapely.points(xy[~ok]))))


def max_field_excess_where_m(region: Polygon, positions_m: FloatArray, mask: BoolArray) -> float:
    """:func:`max_field_excess_m` over the samples (i, k) where the (n, M) ``mask`` holds."""
    convex = convex_ring(region)
    if convex is None:
        return max_field_excess_m(region, positions_m[mask][None])
    return _convex_excess_m(region, convex, positions_m, mask)


def _convex_excess_m(region: Polygon, convex: tuple[FloatArray, FloatArray], positions_m: FloatArray,
                     mask: BoolArray) -> float:
    """The convex ``region``'s excess over the samples (i, k) where the (n, M) ``mask`` holds."""
    pos = np.ascontiguousarray(positions_m, dtype=np.float64)
    sel = np.ascontiguousarray(mask, dtype=np.bool_)
    inside = np.empty(sel.shape, dtype=np.bool_)
    if inside_convex_kernel(pos, sel, convex[0], convex[1], inside) == 0:
        return 0.0
    out = pos[..., :2][~inside & sel]
    return float(np.max(shapely.distance(region, shapely.points(out))))


def violation(
    field: Field, positions_m: FloatArray, min_separation: float, region: Polygon | None = None,
    clearance_min_m: float = 0.0,
) -> str | None:
    """None when the samples meet the guarantees, else the first reason they do not.

    ``clearance_min_m`` is the distance every sample keeps from every keep-out surface
    (R0 + margin): the tracking buffer.
    """
    return checked_margins(field, positions_m, min_separation, region, clearance_min_m)[0]


def checked_margins(
    field: Field, positions_m: FloatArray, min_separation: float, region: Polygon | None = None,
    clearance_min_m: float = 0.0,
) -> tuple[str | None, float, float]:
    """:func:`violation` and, from the same arrays, the smallest clearance and separation (m)."""
    n = positions_m.shape[0]
    if positions_m.shape[1] == 0:
        return None, float("inf"), float("inf")
    clr_min = sep_min = float("inf")
    pos = np.ascontiguousarray(positions_m, dtype=np.float64)
    if field.obstacles:
        clr_min, i, k = clearance_min_kernel(pos, *_keepouts(field))
        if clr_min < clearance_min_m - TOLERANCE_M:
            return (f"drone {i} comes within {clr_min:.3f} m of a keep-out (tracking buffer "
                    f"{clearance_min_m} m) at ({positions_m[i, k, 0]:.2f}, {positions_m[i, k, 1]:.2f})",
                    clr_min, sep_min)
    if n > 1:
        sep_min, j = separation_min_kernel(pos)
        if sep_min < min_separation - TOLERANCE_M:
            return f"two drones come {sep_min:.3f} m apart (< {min_separation} m) at sample {j}", clr_min, sep_min
    if region is not None:
        excess = max_field_excess_m(region, pos)
        if excess > TOLERANCE_M:
            return f"a drone leaves the field plus margin by {excess:.3f} m", clr_min, sep_min
    return None, clr_min, sep_min

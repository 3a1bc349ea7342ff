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

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from agri_common.field import Field
from agri_common.types import BoolArray, FloatArray

TOLERANCE_M = 1e-6


def field_region(field: Field, margin_m: float | None) -> Polygon:
    """The field plus margin: the boundary grown by the margin with mitred corners."""
    m = field.keepout_margin_m if margin_m is None else margin_m
    if m <= 0.0:
        return field.boundary
    region = field.boundary.buffer(m, join_style="mitre")
    return region if isinstance(region, Polygon) else field.boundary


def contains_xy(region: Polygon, x: FloatArray, y: FloatArray) -> BoolArray:
    """Points inside ``region`` or within ``TOLERANCE_M`` of its edge.

    A convex region without holes (the paper's fields) is tested edge by edge
    (half-planes, element-wise); any other goes to ``shapely.contains_xy`` on the
    region grown by the tolerance.
    """
    hull = region.convex_hull
    if region.interiors or not isinstance(hull, Polygon) or hull.area - region.area > 1e-9 * max(hull.area, 1.0):
        return np.asarray(shapely.contains_xy(region.buffer(TOLERANCE_M), x, y))
    ring = np.asarray(orient(hull, 1.0).exterior.coords)  # counter-clockwise: inside is on the left
    inside = np.ones(np.shape(x), dtype=np.bool_)
    for (ax, ay), (bx, by) in itertools.pairwise(ring):
        length = float(np.hypot(bx - ax, by - ay))
        if length > 0.0:
            inside &= (bx - ax) * (y - ay) - (by - ay) * (x - ax) >= -TOLERANCE_M * length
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


def min_clearance_m(field: Field, positions_m: FloatArray) -> float:
    """Smallest distance of any sample to any keep-out surface (R0 + margin) (m); inf without obstacles."""
    if not field.obstacles or positions_m.size == 0:
        return float("inf")
    return float(np.min(keepout_clearance_m(field, positions_m)))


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
    d = pairwise_min_distance_m(positions_m)
    return float(np.min(d)) if d.size else float("inf")


def max_field_excess_m(region: Polygon, positions_m: FloatArray) -> float:
    """Largest distance by which a sample lies outside ``region`` (m); 0 when all are inside."""
    xy = positions_m[..., :2].reshape(-1, 2)
    inside = contains_xy(region, xy[:, 0], xy[:, 1])
    if np.all(inside):
        return 0.0
    out = xy[~inside]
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
    if field.obstacles:
        clr = keepout_clearance_m(field, positions_m)
        k_min = int(np.argmin(clr))
        clr_min = float(clr.flat[k_min])
        if clr_min < clearance_min_m - TOLERANCE_M:
            i, k = np.unravel_index(k_min, clr.shape)
            return (f"drone {i} comes within {clr_min:.3f} m of a keep-out (tracking buffer "
                    f"{clearance_min_m} m) at ({positions_m[i, k, 0]:.2f}, {positions_m[i, k, 1]:.2f})",
                    clr_min, sep_min)
    if n > 1:
        d = pairwise_min_distance_m(positions_m)
        j = int(np.argmin(d))
        sep_min = float(d[j])
        if sep_min < min_separation - TOLERANCE_M:
            return f"two drones come {sep_min:.3f} m apart (< {min_separation} m) at sample {j}", clr_min, sep_min
    if region is not None:
        excess = max_field_excess_m(region, positions_m)
        if excess > TOLERANCE_M:
            return f"a drone leaves the field plus margin by {excess:.3f} m", clr_min, sep_min
    return None, clr_min, sep_min

"""The formation's cross line: lateral axes, keep-out chords, field limits, envelopes.

At every sample ``k`` all drones of the formation sit on one line through the leader,
``p_i(k) = leader(k) + s_i(k) u(k)``, with ``u(k)`` the lateral axis (left normal of
the heading; fixed in the world frame or turning with the path). A drone whose lane
keeps its offset ``s_i = o_i``; a detouring drone changes only ``s_i``. Because the
drones share the line at equal time, their distance is exactly ``|s_i - s_j|``, so
separation becomes a 1-D spacing constraint, and a keep-out disc becomes a forbidden
chord ``[c - h, c + h]`` of the line. All lengths are metres in the ENU plane.
"""

from __future__ import annotations

import weakref

import numpy as np
from shapely.geometry import Polygon

from agri_common.jit import jit
from agri_common.jit import jit_fast as njit
from agri_common.types import BoolArray, FloatArray, IntArray
from agri_formation.config import OffsetFrame


def lateral_axes(yaw_rad: FloatArray, spray: BoolArray, frame: OffsetFrame) -> FloatArray:
    """(N, 2) unit lateral axes: the left normal ``(-sin yaw, cos yaw)`` of the heading.

    WORLD holds the axis of the first spray sample (the first sample when none sprays).
    """
    yaw = np.asarray(yaw_rad, dtype=np.float64)
    if frame is OffsetFrame.WORLD:
        return np.tile(first_lateral_axis(yaw, spray, frame), (yaw.shape[0], 1))
    return np.stack([-np.sin(yaw), np.cos(yaw)], axis=1)


def first_lateral_axis(yaw_rad: FloatArray, spray: BoolArray, frame: OffsetFrame) -> FloatArray:
    """``lateral_axes(yaw_rad, spray, frame)[0]`` without the others (non-empty ``yaw_rad``)."""
    yaw = np.asarray(yaw_rad, dtype=np.float64)
    if frame is OffsetFrame.WORLD:
        on = np.asarray(spray, dtype=np.bool_)
        k = int(np.argmax(on)) if on.shape[0] else 0
        y0 = float(yaw[k] if on.shape[0] and on[k] else yaw[0])
    else:
        y0 = float(yaw[0])
    return np.array([-np.sin(y0), np.cos(y0)])


def runs(mask: BoolArray) -> list[tuple[int, int]]:
    """Half-open (start, stop) index pairs of the True runs of a 1-D mask."""
    edges = np.diff(np.concatenate(([0], np.asarray(mask).astype(np.int8), [0])))
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist(), strict=True))


def arclength_m(xy_m: FloatArray) -> FloatArray:
    """(N,) cumulative path length of a polyline, starting at 0 (m)."""
    steps = np.linalg.norm(np.diff(xy_m, axis=0), axis=1)
    return np.concatenate(([0.0], np.cumsum(steps)))


def keepout_chords(
    origin_m: FloatArray, axis: FloatArray, centers_m: FloatArray, radii_m: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Where each keep-out disc cuts each cross line.

    Returns ``(c, h, w)``, each (N, K): the coordinate ``c`` along the line of the
    disc centre's foot, the half-chord ``h`` (NaN when the line misses the disc) and
    the centre's signed distance ``w`` from the line.
    """
    rel = centers_m[None, :, :] - origin_m[:, None, :]
    c = rel[..., 0] * axis[:, None, 0] + rel[..., 1] * axis[:, None, 1]
    w = rel[..., 0] * axis[:, None, 1] - rel[..., 1] * axis[:, None, 0]
    h2 = radii_m[None, :] ** 2 - w**2
    h = np.where(h2 > 0.0, np.sqrt(np.maximum(h2, 0.0)), np.nan)
    return c, h, w


def field_limits(origin_m: FloatArray, axis: FloatArray, region: Polygon) -> tuple[FloatArray, FloatArray]:
    """(N,) lower and upper coordinate along each cross line of the region's edge.

    The limits are the nearest edge crossings on either side of the line's origin
    (the leader), so for a convex region the interval is the line's chord of it.
    A line whose origin lies outside the region (even-odd rule over its rings) gets (0, 0).
    """
    rings, starts = _region_rings(region)
    lo, hi = np.empty(origin_m.shape[0]), np.empty(origin_m.shape[0])
    _field_limits_kernel(np.ascontiguousarray(origin_m, dtype=np.float64), np.ascontiguousarray(axis, dtype=np.float64),
                         rings, starts, lo, hi)
    return lo, hi


_RINGS: dict[int, tuple[weakref.ref[Polygon], FloatArray, IntArray]] = {}


def _region_rings(region: Polygon) -> tuple[FloatArray, IntArray]:
    """The region's rings (exterior first) stacked, and where each starts (one more entry: the
    end); kept per region object (geometries are immutable) while it lives."""
    known = _RINGS.get(id(region))
    if known is not None and known[0]() is region:
        return known[1], known[2]
    rings = [np.asarray(region.exterior.coords, dtype=np.float64)]
    rings += [np.asarray(ring.coords, dtype=np.float64) for ring in region.interiors]
    starts = np.cumsum([0] + [r.shape[0] for r in rings]).astype(np.int64)
    stacked = np.ascontiguousarray(np.concatenate(rings))
    if len(_RINGS) >= 64:
        _RINGS.clear()
    _RINGS[id(region)] = (weakref.ref(region), stacked, starts)
    return stacked, starts


@jit
def _field_limits_kernel(  # noqa: PLR0917 (a numba kernel: positional arguments)
    origin: FloatArray, axis: FloatArray, rings: FloatArray, starts: IntArray, lo: FloatArray, hi: FloatArray
) -> None:
    """:func:`field_limits` per line: ``origin + s axis = a + t e`` solved for each edge of the
    exterior ring (``rings[starts[0]:starts[1]]``, closed) as numpy's broadcast did (Cramer's
    rule, a hit where ``|den| > 1e-12`` and ``0 <= t <= 1``), the nearest ``s >= 0`` and
    ``s <= 0``; (0, 0) where the origin is outside the rings by the even-odd rule."""
    for q in range(origin.shape[0]):
        ox, oy, ax, ay = origin[q, 0], origin[q, 1], axis[q, 0], axis[q, 1]
        s_lo, s_hi = -np.inf, np.inf
        for e in range(starts[0], starts[1] - 1):
            a0, a1 = rings[e, 0], rings[e, 1]
            e0, e1 = rings[e + 1, 0] - a0, rings[e + 1, 1] - a1
            den = ax * (-e1) + ay * e0
            if abs(den) > 1e-12:
                rx, ry = a0 - ox, a1 - oy
                s = (rx * (-e1) + ry * e0) / den
                t = (ax * ry - ay * rx) / den
                if t >= 0.0 and t <= 1.0:
                    if s >= 0.0:
                        s_hi = min(s_hi, s)
                    if s <= 0.0:
                        s_lo = max(s_lo, s)
        inside = False
        for r in range(starts.shape[0] - 1):
            for e in range(starts[r], starts[r + 1] - 1):
                x1, y1, x2, y2 = rings[e, 0], rings[e, 1], rings[e + 1, 0], rings[e + 1, 1]
                if (y1 > oy) != (y2 > oy) and ox < x1 + (oy - y1) * (x2 - x1) / (y2 - y1):
                    inside = not inside
        lo[q], hi[q] = (s_lo, s_hi) if inside else (0.0, 0.0)


_KERNEL_SLOPE = 1.5  # max |K'| of the bump K(u) = 1 - 3u^2 + 2|u|^3
_KERNEL_CURVATURE = 6.0  # max |K''|


@njit
def _bump_max(coord: FloatArray, cols: IntArray, r: FloatArray, w: FloatArray, out: FloatArray) -> None:
    """``out = max(out, r_t K((coord - coord[cols_t]) / w_t))`` over the bumps t, each over the
    samples within its half-width, but only where it can be the max.

    The half-width grows with the height, and K decreases with ``|u|``: a bump at least as
    high as t and no farther from a sample than t's centre is at least t's value there. So
    the bumps go highest first, and each one's walk outwards from its centre stops at the
    first centre of a bump already done (from there on that bump is at least as high;
    beyond its reach both are zero). The max is the one over every bump, up to the rounding
    of K (exact where K rounds monotonically: on the paper's fields the plans are
    bit-identical)."""
    n = coord.shape[0]
    done = np.zeros(n, dtype=np.bool_)
    for t in np.argsort(-r, kind="mergesort"):
        j = cols[t]
        rt, wt, c = r[t], w[t], coord[j]
        out[j] = max(out[j], rt)
        k = j - 1
        while k >= 0 and c - coord[k] < wt and not done[k]:
            u = (c - coord[k]) / wt
            out[k] = max(out[k], rt * (1.0 - u * u * (3.0 - 2.0 * u)))
            k -= 1
        k = j + 1
        while k < n and coord[k] - c < wt and not done[k]:
            u = (coord[k] - c) / wt
            out[k] = max(out[k], rt * (1.0 - u * u * (3.0 - 2.0 * u)))
            k += 1
        done[j] = True


@njit
def _bump_max_every(coord: FloatArray, cols: IntArray, r: FloatArray, w: FloatArray, out: FloatArray) -> None:
    """:func:`_bump_max` evaluating every bump at every sample in its reach (the reference)."""
    n = coord.shape[0]
    for t in range(cols.shape[0]):
        j = cols[t]
        rt, wt, c = r[t], w[t], coord[j]
        k = j
        while k >= 0 and c - coord[k] < wt:
            u = (c - coord[k]) / wt
            out[k] = max(out[k], rt * (1.0 - u * u * (3.0 - 2.0 * u)))
            k -= 1
        k = j + 1
        while k < n and coord[k] - c < wt:
            u = (coord[k] - c) / wt
            out[k] = max(out[k], rt * (1.0 - u * u * (3.0 - 2.0 * u)))
            k += 1


def bump_half_width(r: FloatArray, slope: float, min_width: float, max_curvature: float = np.inf) -> FloatArray:
    """Half-width ``max(min_width, 1.5 r / slope, sqrt(6 r / max_curvature))`` of the bumps of :func:`envelope`."""
    r = np.asarray(r, dtype=np.float64)
    out: FloatArray = np.maximum.reduce([
        np.full(r.shape, min_width), r * _KERNEL_SLOPE / slope, np.sqrt(_KERNEL_CURVATURE * r / max_curvature)
    ])
    return out


def envelope(
    required: FloatArray, coord: FloatArray, slope: float, min_width: float, max_curvature: float = np.inf
) -> FloatArray:
    """Smallest-peak smooth upper envelope of a non-negative requirement.

    ``E(k) = max_j r_j K((coord_k - coord_j) / W_j)`` (a numba loop over each bump's
    reach), with the C1 bump
    ``K(u) = 1 - 3u^2 + 2|u|^3`` and half-width
    ``W_j = max(min_width, 1.5 r_j / slope, sqrt(6 r_j / kappa))``,
    so that ``E >= r`` at every sample, ``E <= max r`` (no overshoot at the peak, where
    a detour meets the next constraint), each kernel's slope is <= ``slope`` and its
    curvature <= ``kappa = max_curvature``, and E is C1 where one kernel dominates.
    ``coord`` is non-decreasing (arc length or time).
    """
    r = np.asarray(required, dtype=np.float64)
    out = np.zeros_like(r)
    support = np.flatnonzero(r > 0.0)
    if support.size == 0:
        return out
    rs = r[support]
    widths = bump_half_width(rs, slope, min_width, max_curvature)
    _bump_max(np.ascontiguousarray(coord, dtype=np.float64), support, rs, widths, out)
    out[support] = np.maximum(out[support], rs)
    return out

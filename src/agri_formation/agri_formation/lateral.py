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

import numpy as np
import shapely
from shapely.geometry import Polygon

from agri_common.types import BoolArray, FloatArray
from agri_formation.config import OffsetFrame


def lateral_axes(yaw_rad: FloatArray, spray: BoolArray, frame: OffsetFrame) -> FloatArray:
    """(N, 2) unit lateral axes: the left normal ``(-sin yaw, cos yaw)`` of the heading.

    WORLD holds the axis of the first spray sample (the first sample when none sprays).
    """
    yaw = np.asarray(yaw_rad, dtype=np.float64)
    if frame is OffsetFrame.WORLD:
        on = np.flatnonzero(spray)
        y0 = float(yaw[on[0]] if on.size else yaw[0])
        return np.tile(np.array([-np.sin(y0), np.cos(y0)]), (yaw.shape[0], 1))
    return np.stack([-np.sin(yaw), np.cos(yaw)], axis=1)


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
    A line whose origin lies outside the region gets (0, 0).
    """
    ring = np.asarray(region.exterior.coords, dtype=np.float64)
    a = ring[:-1]
    e = ring[1:] - a
    n = origin_m.shape[0]
    lo = np.full(n, -np.inf)
    hi = np.full(n, np.inf)
    # Solve origin + s*axis = a + t*e for (s, t) per sample and edge.
    den = axis[:, None, 0] * (-e[None, :, 1]) + axis[:, None, 1] * e[None, :, 0]
    rx = a[None, :, 0] - origin_m[:, None, 0]
    ry = a[None, :, 1] - origin_m[:, None, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (rx * (-e[None, :, 1]) + ry * e[None, :, 0]) / den
        t = (axis[:, None, 0] * ry - axis[:, None, 1] * rx) / den
    hit = (np.abs(den) > 1e-12) & (t >= 0.0) & (t <= 1.0)
    s_hi = np.where(hit & (s >= 0.0), s, np.inf)
    s_lo = np.where(hit & (s <= 0.0), s, -np.inf)
    hi = np.min(s_hi, axis=1)
    lo = np.max(s_lo, axis=1)
    outside = ~shapely.contains_xy(region, origin_m[:, 0], origin_m[:, 1])
    lo[outside] = 0.0
    hi[outside] = 0.0
    return lo, hi


_MAX_KERNELS = 96


def _raised_cosine(u: FloatArray) -> FloatArray:
    a = np.minimum(np.abs(u), 1.0)
    out: FloatArray = 0.5 * (1.0 + np.cos(np.pi * a))
    return out


def envelope(
    required: FloatArray, coord: FloatArray, slope: float, min_width: float, max_curvature: float = np.inf
) -> FloatArray:
    """Smallest-peak smooth upper envelope of a non-negative requirement.

    ``E(k) = max_j r_j K((coord_k - coord_j) / W_j)`` with the raised-cosine kernel
    ``K`` and half-width ``W_j = max(min_width, r_j pi / (2 slope), pi sqrt(r_j / (2 kappa)))``,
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
    widths = np.maximum.reduce([
        np.full(rs.shape, min_width), rs * np.pi / (2.0 * slope), np.pi * np.sqrt(rs / (2.0 * max_curvature))
    ])
    wmax = float(widths.max())
    # Split the support into groups whose windows do not interact.
    gaps = np.flatnonzero(np.diff(coord[support]) > 2.0 * wmax)
    for grp in np.split(np.arange(support.size), gaps + 1):
        cols = support[grp]
        wcols = widths[grp]
        lo = int(np.searchsorted(coord, coord[cols[0]] - wmax, side="left"))
        hi = int(np.searchsorted(coord, coord[cols[-1]] + wmax, side="right"))
        rows = np.arange(lo, hi)
        # Kernels of at most _MAX_KERNELS columns (every k-th support sample and the peak);
        # the final max with r keeps E >= r exactly at the skipped samples.
        stride = max(1, cols.size // _MAX_KERNELS)
        pick = np.unique(np.concatenate((np.arange(0, cols.size, stride), [int(np.argmax(r[cols]))])))
        cb, wb = cols[pick], wcols[pick]
        u = (coord[rows][:, None] - coord[cb][None, :]) / wb[None, :]
        best = np.max(r[cb][None, :] * _raised_cosine(u), axis=1)
        out[lo:hi] = np.maximum(out[lo:hi], best)
    out[support] = np.maximum(out[support], r[support])
    return out

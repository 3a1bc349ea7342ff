"""The section-control window's raster (:class:`agri_common.coverage.CoverageGrid` of a
box, cell for cell ``make_grid``'s) and the samples near a box, in numba."""

# ruff: noqa: PLR0917  (numba kernels take positional arguments only)
from __future__ import annotations

import numpy as np

from agri_common.coverage import CoverageGrid, grid_axes
from agri_common.field import Field
from agri_common.jit import jit
from agri_common.types import BoolArray, FloatArray


@jit
def _ring_mask(ring: FloatArray, xs: FloatArray, ys: FloatArray, mask: BoolArray) -> None:
    """``mask ^=`` the cells whose centre is inside the closed ``ring`` by the even-odd rule:
    :func:`agri_common.coverage.polygon_mask`'s scanline, crossing for crossing."""
    n_e = ring.shape[0] - 1
    xc = np.empty(n_e)
    for i in range(ys.shape[0]):
        yy = ys[i]
        m = 0
        for e in range(n_e):
            ax, ay, bx, by = ring[e, 0], ring[e, 1], ring[e + 1, 0], ring[e + 1, 1]
            if (ay <= yy < by) or (by <= yy < ay):
                xc[m] = ax + (yy - ay) * (bx - ax) / (by - ay)
                m += 1
        if m == 0:
            continue
        xc[:m].sort()
        # cell j toggles iff an odd number of crossings is <= xs[j]: those of [row[p], row[p+1])
        for p in range(0, m, 2):
            j_a = np.searchsorted(xs, xc[p], side="left")
            j_b = np.searchsorted(xs, xc[p + 1], side="left") if p + 1 < m else xs.shape[0]
            for j in range(j_a, j_b):
                mask[i, j] = not mask[i, j]


@jit
def _disc_mask(cx: float, cy: float, r: float, xs: FloatArray, ys: FloatArray, mask: BoolArray) -> None:
    """``mask |=`` cells whose centre is within ``r`` of (cx, cy), over the cells
    :func:`agri_common.coverage.make_grid` visits (``searchsorted`` of the disc's box)."""
    j0, j1 = np.searchsorted(xs, cx - r), np.searchsorted(xs, cx + r)
    i0, i1 = np.searchsorted(ys, cy - r), np.searchsorted(ys, cy + r)
    for i in range(i0, i1):
        dy = ys[i] - cy
        for j in range(j0, j1):
            dx = xs[j] - cx
            if dx * dx + dy * dy <= r * r:
                mask[i, j] = True


def window_grid(field: Field, resolution_m: float, bounds_m: tuple[float, float, float, float]) -> CoverageGrid:
    """``agri_common.coverage.make_grid(field, resolution_m, bounds_m=bounds_m)``, cell for
    cell, with the scanline and the discs in numba (the numpy form walks rows in Python)."""
    x0, y0, xs, ys = grid_axes(field, resolution_m, bounds_m=bounds_m)  # make_grid's lattice and window
    ny, nx = ys.size, xs.size
    in_field = np.zeros((ny, nx), dtype=np.bool_)
    for ring in (field.boundary.exterior, *field.boundary.interiors):
        _ring_mask(np.ascontiguousarray(ring.coords, dtype=np.float64), xs, ys, in_field)
    excluded = np.zeros_like(in_field)
    for ob in field.obstacles:
        _disc_mask(float(ob.center_m[0]), float(ob.center_m[1]), float(ob.radius_m), xs, ys, excluded)
    for zone in field.no_spray_zones:
        zmask = np.zeros_like(in_field)
        for ring in (zone.exterior, *zone.interiors):
            _ring_mask(np.ascontiguousarray(ring.coords, dtype=np.float64), xs, ys, zmask)
        excluded |= zmask
    return CoverageGrid(x0, y0, resolution_m, (ny, nx), in_field, excluded, field.area_m2)


@jit
def box_columns(xy: FloatArray, x_lo: float, y_lo: float, x_hi: float, y_hi: float) -> tuple[int, int]:
    """The first and one past the last sample k at which some drone of (n, N, >=2) ``xy`` is
    inside the closed box; (0, 0) when none is."""
    first, stop = -1, 0
    for k in range(xy.shape[1]):
        for i in range(xy.shape[0]):
            x, y = xy[i, k, 0], xy[i, k, 1]
            if x >= x_lo and x <= x_hi and y >= y_lo and y <= y_hi:
                if first < 0:
                    first = k
                stop = k + 1
                break
    return max(first, 0), stop


@jit
def run_boxes(xy: FloatArray, mask: BoolArray, pad: float) -> FloatArray:
    """Per run of ``mask[i]`` (drone by drone), the bounding box (min_x, min_y, max_x, max_y)
    of the drone's samples ``xy[i]`` on it, grown by ``pad``."""
    n, m = mask.shape
    count = 0
    for i in range(n):
        for k in range(m):
            if mask[i, k] and (k == 0 or not mask[i, k - 1]):
                count += 1
    out = np.empty((count, 4))
    t = -1
    for i in range(n):
        for k in range(m):
            if not mask[i, k]:
                continue
            x, y = xy[i, k, 0], xy[i, k, 1]
            if k == 0 or not mask[i, k - 1]:
                t += 1
                out[t, 0], out[t, 1], out[t, 2], out[t, 3] = x, y, x, y
            else:
                out[t, 0], out[t, 1] = min(out[t, 0], x), min(out[t, 1], y)
                out[t, 2], out[t, 3] = max(out[t, 2], x), max(out[t, 3], y)
    for t in range(count):
        out[t, 0] -= pad
        out[t, 1] -= pad
        out[t, 2] += pad
        out[t, 3] += pad
    return out


@jit
def window_masks(
    xy: FloatArray, cand_all: BoolArray, spray: BoolArray, w0: int, w1: int, box: FloatArray, reach: FloatArray,
) -> tuple[FloatArray, BoolArray, BoolArray, BoolArray]:
    """The samples ``w0 <= k < w1`` of a window: the drones' (x, y) (n, W, 2), ``near`` (inside
    the closed ``reach`` box, so a disc there can touch the window's raster), ``cand``
    (``cand_all`` inside the closed ``box``) and ``spray & near``."""
    n, w = xy.shape[0], w1 - w0
    pts = np.empty((n, w, 2))
    near = np.empty((n, w), dtype=np.bool_)
    cand = np.empty((n, w), dtype=np.bool_)
    spray_near = np.empty((n, w), dtype=np.bool_)
    for i in range(n):
        for q in range(w):
            x, y = xy[i, w0 + q, 0], xy[i, w0 + q, 1]
            pts[i, q, 0], pts[i, q, 1] = x, y
            near[i, q] = x >= reach[0] and x <= reach[2] and y >= reach[1] and y <= reach[3]
            cand[i, q] = cand_all[i, w0 + q] and x >= box[0] and x <= box[2] and y >= box[1] and y <= box[3]
            spray_near[i, q] = spray[i, w0 + q] and near[i, q]
    return pts, near, cand, spray_near

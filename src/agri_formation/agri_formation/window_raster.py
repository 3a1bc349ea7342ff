"""The section-control window's raster (:class:`agri_common.coverage.CoverageGrid` of a
box, cell for cell ``make_grid``'s) and the samples near a box, in numba."""

# ruff: noqa: PLR0917  (numba kernels take positional arguments only)
from __future__ import annotations

import math

import numpy as np

from agri_common.coverage import CoverageGrid
from agri_common.field import Field
from agri_common.jit import jit
from agri_common.types import BoolArray, FloatArray, IntArray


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


FieldShapes = tuple[FloatArray, IntArray, IntArray, int, FloatArray]
"""A field's rings as arrays, for :func:`window_cells`: every ring's vertices (R, 2) one after
another, the offsets of the rings (n_rings + 1), each ring's no-spray zone (-1: the
boundary's), the number of zones, and the obstacle discs (x, y, radius) (D, 3)."""


def field_shapes(field: Field) -> FieldShapes:
    """:data:`FieldShapes` of ``field``, read once for all of a plan's windows."""
    rings = [(-1, ring) for ring in (field.boundary.exterior, *field.boundary.interiors)]
    for z, zone in enumerate(field.no_spray_zones):
        rings += [(z, ring) for ring in (zone.exterior, *zone.interiors)]
    coords = [np.asarray(ring.coords, dtype=np.float64).reshape(-1, 2) for _, ring in rings]
    off = np.zeros(len(coords) + 1, dtype=np.int64)
    off[1:] = np.cumsum([c.shape[0] for c in coords])
    discs = np.array([(float(ob.center_m[0]), float(ob.center_m[1]), float(ob.radius_m)) for ob in field.obstacles],
                     dtype=np.float64).reshape(-1, 3)
    return (np.ascontiguousarray(np.concatenate(coords)), off, np.array([z for z, _ in rings], dtype=np.int64),
            len(field.no_spray_zones), discs)


def window_lattice(field_min_m: tuple[float, float], resolution_m: float, bounds_m: tuple[float, float, float, float],
                   ) -> tuple[float, float, int, int]:
    """(x0, y0, ny, nx) of ``agri_common.coverage.grid_axes(field, resolution_m,
    bounds_m=bounds_m)`` (the default pad; ``field_min_m``: the field's min x, min y), the
    same arithmetic without its arrays and checks."""
    x0, y0 = field_min_m[0] - 10.0, field_min_m[1] - 10.0
    j0 = math.floor((bounds_m[0] - x0) / resolution_m)
    i0 = math.floor((bounds_m[1] - y0) / resolution_m)
    nx = math.ceil((bounds_m[2] - x0) / resolution_m) - j0
    ny = math.ceil((bounds_m[3] - y0) / resolution_m) - i0
    return x0 + j0 * resolution_m, y0 + i0 * resolution_m, ny, nx


@jit
def window_cells(
    x0: float, y0: float, res: float, ny: int, nx: int, rings: FloatArray, ring_off: IntArray, ring_zone: IntArray,
    n_zones: int, discs: FloatArray,
) -> tuple[BoolArray, BoolArray, IntArray, IntArray, IntArray]:
    """A window's raster in one kernel: ``in_field`` and ``excluded`` (``make_grid``'s, cell for
    cell), its sprayable cells (in the field, not excluded; flat, row-major), per flat cell its
    sprayable index (-1: none), and per row ``i`` the first sprayable cell of row ``i`` or after
    (ny + 1; :func:`agri_formation.section_kernels._row_starts`)."""
    xs = np.empty(nx)
    for j in range(nx):
        xs[j] = x0 + (j + 0.5) * res
    ys = np.empty(ny)
    for i in range(ny):
        ys[i] = y0 + (i + 0.5) * res
    in_field = np.zeros((ny, nx), dtype=np.bool_)
    excluded = np.zeros((ny, nx), dtype=np.bool_)
    for g in range(ring_zone.shape[0]):
        if ring_zone[g] < 0:
            _ring_mask(rings[ring_off[g]:ring_off[g + 1]], xs, ys, in_field)
    for d in range(discs.shape[0]):
        _disc_mask(discs[d, 0], discs[d, 1], discs[d, 2], xs, ys, excluded)
    if n_zones > 0:
        zmask = np.zeros((ny, nx), dtype=np.bool_)
        for z in range(n_zones):
            for i in range(ny):
                for j in range(nx):
                    zmask[i, j] = False
            for g in range(ring_zone.shape[0]):
                if ring_zone[g] == z:
                    _ring_mask(rings[ring_off[g]:ring_off[g + 1]], xs, ys, zmask)
            for i in range(ny):
                for j in range(nx):
                    excluded[i, j] = excluded[i, j] or zmask[i, j]
    index = np.full(ny * nx, -1, dtype=np.int64)
    row_starts = np.zeros(ny + 1, dtype=np.int64)
    count = 0
    for i in range(ny):
        row_starts[i] = count
        for j in range(nx):
            if in_field[i, j] and not excluded[i, j]:
                index[i * nx + j] = count
                count += 1
    row_starts[ny] = count
    cells = np.empty(count, dtype=np.int64)
    count = 0
    for c in range(ny * nx):
        if index[c] >= 0:
            cells[count] = c
            count += 1
    return in_field, excluded, cells, index, row_starts


def window_grid(
    field: Field, resolution_m: float, bounds_m: tuple[float, float, float, float], shapes: FieldShapes | None = None,
) -> CoverageGrid:
    """``agri_common.coverage.make_grid(field, resolution_m, bounds_m=bounds_m)``, cell for
    cell, in numba (:func:`window_cells`; the numpy form walks rows in Python); ``shapes``:
    :func:`field_shapes` of ``field``, when the caller has it."""
    x0, y0, ny, nx = window_lattice(field.bounds_m[:2], resolution_m, bounds_m)
    in_field, excluded, _, _, _ = window_cells(x0, y0, resolution_m, ny, nx,
                                               *(field_shapes(field) if shapes is None else shapes))
    return CoverageGrid(x0, y0, resolution_m, (ny, nx), in_field, excluded, field.area_m2)


@jit
def window_boxes(xy: FloatArray, mask: BoolArray, pad: float, r: float) -> tuple[FloatArray, IntArray]:
    """Section control's windows: the bounding boxes (min_x, min_y, max_x, max_y) (K, 4) of the
    runs of ``mask[i]`` (drone by drone) over the drone's samples ``xy[i]``, grown by ``pad``,
    overlapping ones merged (the first overlapping pair, into the first, until none is left);
    and per window the first and one past the last sample k (K, 2) at which some drone of
    (n, N, >=2) ``xy`` is inside the closed box grown by ``r`` (its reach; (0, 0): none), in
    one pass over the samples."""
    n, m = mask.shape
    count = 0
    for i in range(n):
        for k in range(m):
            if mask[i, k] and (k == 0 or not mask[i, k - 1]):
                count += 1
    box = np.empty((count, 4))
    t = -1
    for i in range(n):
        for k in range(m):
            if not mask[i, k]:
                continue
            x, y = xy[i, k, 0], xy[i, k, 1]
            if k == 0 or not mask[i, k - 1]:
                t += 1
                box[t, 0], box[t, 1], box[t, 2], box[t, 3] = x, y, x, y
            else:
                box[t, 0], box[t, 1] = min(box[t, 0], x), min(box[t, 1], y)
                box[t, 2], box[t, 3] = max(box[t, 2], x), max(box[t, 3], y)
    for u in range(count):
        box[u, 0] -= pad
        box[u, 1] -= pad
        box[u, 2] += pad
        box[u, 3] += pad
    merged = True
    while merged:
        merged = False
        for u in range(count):
            for v in range(u + 1, count):
                if box[u, 0] <= box[v, 2] and box[v, 0] <= box[u, 2] and box[u, 1] <= box[v, 3] \
                        and box[v, 1] <= box[u, 3]:
                    box[u, 0], box[u, 1] = min(box[u, 0], box[v, 0]), min(box[u, 1], box[v, 1])
                    box[u, 2], box[u, 3] = max(box[u, 2], box[v, 2]), max(box[u, 3], box[v, 3])
                    for s in range(v, count - 1):  # scalar copies: a slice assignment compiles slowly
                        box[s, 0], box[s, 1], box[s, 2], box[s, 3] = box[s + 1, 0], box[s + 1, 1], box[s + 1, 2], \
                            box[s + 1, 3]
                    count -= 1
                    merged = True
                    break
            if merged:
                break
    reach = np.empty((count, 4))
    for u in range(count):
        reach[u, 0], reach[u, 1] = box[u, 0] - r, box[u, 1] - r
        reach[u, 2], reach[u, 3] = box[u, 2] + r, box[u, 3] + r
    cols = np.zeros((count, 2), dtype=np.int64)
    # A drone moves at most `step` (its largest step between samples) per sample: from a sample
    # at Chebyshev distance d outside a box, the next floor(d / step) - 1 cannot be inside it.
    # Each drone's first sample inside is searched forwards from its start, its last backwards
    # from its end, so the samples inside are never walked.
    n_k = xy.shape[1]
    for u in range(count):
        cols[u, 0] = n_k
    for i in range(xy.shape[0]):
        step2 = 0.0
        for k in range(1, n_k):
            dx, dy = xy[i, k, 0] - xy[i, k - 1, 0], xy[i, k, 1] - xy[i, k - 1, 1]
            step2 = max(step2, dx * dx + dy * dy)
        inv_step = (1.0 - 1e-9) / math.sqrt(step2) if step2 > 0.0 else 0.0
        for u in range(count):
            lo_x, lo_y, hi_x, hi_y = reach[u, 0], reach[u, 1], reach[u, 2], reach[u, 3]
            k = 0
            while k < n_k:
                x, y = xy[i, k, 0], xy[i, k, 1]
                ex, ey = max(lo_x - x, x - hi_x), max(lo_y - y, y - hi_y)  # two-argument max: compiles fast
                d = max(ex, ey)
                if d <= 0.0:  # inside the closed box
                    break
                k = n_k if step2 == 0.0 else k + max(int(d * inv_step), 1)
            if k >= n_k:
                continue  # never inside
            cols[u, 0] = min(cols[u, 0], k)
            k = n_k - 1
            while True:  # a sample inside exists: this stops
                x, y = xy[i, k, 0], xy[i, k, 1]
                ex, ey = max(lo_x - x, x - hi_x), max(lo_y - y, y - hi_y)  # two-argument max: compiles fast
                d = max(ex, ey)
                if d <= 0.0:
                    break
                k -= max(int(d * inv_step), 1)
            cols[u, 1] = max(cols[u, 1], k + 1)
    for u in range(count):
        if cols[u, 1] == 0:
            cols[u, 0] = 0
    return box[:count].copy(), cols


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

"""numba kernels of section control: discs stamped on a coverage raster.

The raster is that of :class:`agri_common.coverage.CoverageGrid` (cell (i, j) has its
centre at ``(x0 + (j + 0.5) res, y0 + (i + 0.5) res)``, cells flattened row-major);
a disc covers the cells whose centre is within the radius, row span by row span,
as :mod:`agri_common.coverage` rasters a capsule. A pass (one run of valve-on
samples) is the union of the discs at its samples, stamped at most every
``min_step_m`` of path (and at its last sample): with the 0.2 m search raster and a
0.2 m step the union of discs lies inside the exact capsules and misses only cells
within a step of a rim (under 2 mm on a smooth detour; more at a sharp corner).

Compiled with ``agri_common.jit.jit_fast`` (``cache=True``): the first call in a fresh
checkout compiles (a few seconds) and caches the machine code in ``__pycache__``.
"""

# ruff: noqa: PLR0917  (numba kernels take positional arguments only)
from __future__ import annotations

import math

import numpy as np

from agri_common.coverage import CoverageGrid
from agri_common.jit import jit_fast as njit
from agri_common.types import BoolArray, FloatArray, IntArray


@njit
def _disc_rows(y0: float, res: float, ny: int, py: float, r: float) -> tuple[int, int]:
    i_lo = max(math.ceil((py - r - y0) / res - 0.5), 0)
    i_hi = min(math.floor((py + r - y0) / res - 0.5), ny - 1)
    return i_lo, i_hi


@njit
def _row_span(x0: float, y0: float, res: float, nx: int, px: float, py: float, r: float, i: int) -> tuple[int, int]:
    dy = y0 + (i + 0.5) * res - py
    w2 = r * r - dy * dy
    if w2 < 0.0:
        return 0, -1
    w = math.sqrt(w2)
    j_lo = max(math.ceil((px - w - x0) / res - 0.5), 0)
    j_hi = min(math.floor((px + w - x0) / res - 0.5), nx - 1)
    return j_lo, j_hi


@njit
def _stamp_passes(
    x0: float, y0: float, res: float, ny: int, nx: int, xy: FloatArray, on: BoolArray, r: float,
    min_step: float, counts: IntArray, mark: IntArray, pid: int,
) -> int:
    n = xy.shape[0]
    k = 0
    while k < n:
        if not on[k]:
            k += 1
            continue
        pid += 1
        lx, ly = np.inf, np.inf
        while k < n and on[k]:
            px, py = xy[k, 0], xy[k, 1]
            last = k + 1 == n or not on[k + 1]
            if last or (px - lx) ** 2 + (py - ly) ** 2 >= min_step * min_step:
                lx, ly = px, py
                i_lo, i_hi = _disc_rows(y0, res, ny, py, r)
                for i in range(i_lo, i_hi + 1):
                    j_lo, j_hi = _row_span(x0, y0, res, nx, px, py, r, i)
                    for j in range(j_lo, j_hi + 1):
                        c = i * nx + j
                        if mark[c] != pid:
                            mark[c] = pid
                            counts[c] += 1
            k += 1
    return pid


@njit
def _first_last(
    x0: float, y0: float, res: float, ny: int, nx: int, probes: FloatArray, r: float, first: IntArray,
    last: IntArray,
) -> None:
    for k in range(probes.shape[0]):
        px, py = probes[k, 0], probes[k, 1]
        i_lo, i_hi = _disc_rows(y0, res, ny, py, r)
        for i in range(i_lo, i_hi + 1):
            j_lo, j_hi = _row_span(x0, y0, res, nx, px, py, r, i)
            for j in range(j_lo, j_hi + 1):
                c = i * nx + j
                first[c] = min(first[c], k)
                last[c] = max(last[c], k)


@njit
def _new_share(
    x0: float, y0: float, res: float, ny: int, nx: int, probes: FloatArray, r: float, sprayable: BoolArray,
    covered: BoolArray, out: FloatArray,
) -> None:
    for k in range(probes.shape[0]):
        px, py = probes[k, 0], probes[k, 1]
        n_sp = 0
        n_new = 0
        i_lo, i_hi = _disc_rows(y0, res, ny, py, r)
        for i in range(i_lo, i_hi + 1):
            j_lo, j_hi = _row_span(x0, y0, res, nx, px, py, r, i)
            for j in range(j_lo, j_hi + 1):
                c = i * nx + j
                if sprayable[c]:
                    n_sp += 1
                    if not covered[c]:
                        n_new += 1
        out[k] = n_new / n_sp if n_sp > 0 else 0.0


def _geometry(grid: CoverageGrid) -> tuple[float, float, float, int, int]:
    return grid.x0_m, grid.y0_m, grid.resolution_m, grid.shape[0], grid.shape[1]


def pass_counts(grid: CoverageGrid, xy_m: FloatArray, on: BoolArray, radius_m: float) -> IntArray:
    """(flat) number of passes (valve-on runs) of one track covering each cell."""
    counts = np.zeros(grid.shape[0] * grid.shape[1], dtype=np.int64)
    mark = np.zeros_like(counts)
    _stamp_passes(*_geometry(grid), np.ascontiguousarray(xy_m[:, :2], dtype=np.float64),
                  np.ascontiguousarray(on, dtype=np.bool_), radius_m, grid.resolution_m, counts, mark, 0)
    return counts


def first_last_probe(grid: CoverageGrid, probes_xy_m: FloatArray, radius_m: float) -> tuple[IntArray, IntArray]:
    """(flat) first and last probe whose disc covers each cell (``M`` and -1 for none)."""
    m = probes_xy_m.shape[0]
    first = np.full(grid.shape[0] * grid.shape[1], m, dtype=np.int64)
    last = np.full(grid.shape[0] * grid.shape[1], -1, dtype=np.int64)
    _first_last(*_geometry(grid), np.ascontiguousarray(probes_xy_m[:, :2], dtype=np.float64), radius_m, first, last)
    return first, last


def new_share(
    grid: CoverageGrid, probes_xy_m: FloatArray, radius_m: float, sprayable: BoolArray, covered: BoolArray
) -> FloatArray:
    """Per probe, the share of its disc's ``sprayable`` cells that are not ``covered`` (flat masks)."""
    out = np.zeros(probes_xy_m.shape[0])
    _new_share(*_geometry(grid), np.ascontiguousarray(probes_xy_m[:, :2], dtype=np.float64), radius_m,
               np.ascontiguousarray(sprayable), np.ascontiguousarray(covered), out)
    return out


@njit
def _cumsum2(h: IntArray) -> None:
    n0, n1 = h.shape
    for i in range(n0):
        for j in range(1, n1):
            h[i, j] += h[i, j - 1]
    for i in range(1, n0):
        for j in range(n1):
            h[i, j] += h[i - 1, j]


@njit
def best_gap_kernel(
    other: IntArray, pre: BoolArray, post: BoolArray, first: IntArray, last: IntArray, m: int, min_gap: int,
    min_piece_start: int, min_piece_end: int,
) -> tuple[int, int]:
    """The loop form of :func:`agri_formation.section.best_gap` (same arguments and result)."""
    size = m + 2
    c0 = np.zeros((size, size), dtype=np.int64)
    c1 = np.zeros((size, size), dtype=np.int64)
    n1 = 0
    n2 = 0
    no_gap = 0
    for c in range(other.shape[0]):
        f = 0 if pre[c] else first[c] + 1  # pass 1 covers iff f <= a
        lp = m + 1 if post[c] else last[c] + 1  # pass 2 covers iff lp > b
        covered = f <= m or lp == m + 1
        if other[c] >= 2:
            n2 += 1
            no_gap += 1
        elif other[c] == 1:
            n1 += 1
            c1[f, lp] += 1
            if covered:
                no_gap += 1
        else:
            c0[f, lp] += 1
            if not covered:
                no_gap += 1
    _cumsum2(c0)  # c[F, L] = #{f <= F, lp <= L}
    _cumsum2(c1)
    top = size - 1
    best = no_gap
    best_a, best_b = 0, 0
    for a in range(m + 1):
        if a != 0 and a < min_piece_start:
            continue
        for b in range(a + min_gap, m + 1):
            if b != m and m - b < min_piece_end:
                continue
            both0 = c0[a, top] - c0[a, b]  # covered by both passes: twice
            none0 = c0[top, b] - c0[a, b]  # by neither: under-sprayed
            none1 = c1[top, b] - c1[a, b]  # another pass's cells that neither of ours covers
            cost = both0 + none0 + (n1 - none1) + n2
            if cost < best:
                best, best_a, best_b = cost, a, b
    return best_a, best_b

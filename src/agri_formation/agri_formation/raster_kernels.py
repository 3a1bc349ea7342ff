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
from agri_formation.capsule_kernels import STRAIGHT_TOLERANCE_M, capsule_rows, capsule_span, straight_end

_STRAIGHT_RETRY_STEPS = 4
"""Discs stamped after a failed search for a straight stretch before the next search (on a
bend each search would fail again)."""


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
def _flush(nx: int, i: int, lo: int, hi: int, counts: IntArray, mark: IntArray, pid: int, index: IntArray) -> None:
    for j in range(lo, hi + 1):
        c = i * nx + j
        ci = index[c]
        if ci >= 0 and mark[c] != pid:
            mark[c] = pid
            counts[ci] += 1


@njit
def _stamp_passes(
    x0: float, y0: float, res: float, ny: int, nx: int, xy: FloatArray, on: BoolArray, r: float,
    min_step: float, counts: IntArray, mark: IntArray, pid: int, index: IntArray,
) -> int:
    """Add one to ``counts[index[c]]`` (cells with ``index[c] < 0`` are skipped) for each
    cell c that a pass (a run of ``on`` samples) covers, once per pass.

    A pass is stamped as discs at most ``min_step`` of path apart (and at its last sample),
    except its straight stretches of more than two steps
    (:func:`agri_formation.capsule_kernels.straight_end`), which are one capsule each (from a
    disc to the stretch's last sample, where a disc is stamped too). Per raster row, the
    spans of a pass's successive discs and capsules are merged while they overlap or adjoin
    (they do along a path; the merge is written out in the loops, as a helper call it cost
    three times the rest), and a merged run is marked cell by cell only when the next span
    leaves it or the pass ends; ``mark`` (the pass id per cell) keeps a cell that two runs
    of one pass cover counted once. Each cell is visited about once instead of once per disc."""
    n = xy.shape[0]
    run_lo = np.zeros(ny, dtype=np.int64)
    run_hi = np.full(ny, -1, dtype=np.int64)
    tol = STRAIGHT_TOLERANCE_M
    k = 0
    while k < n:
        if not on[k]:
            k += 1
            continue
        pid += 1
        lx, ly = np.inf, np.inf
        row_min, row_max = ny, -1
        skip = 0
        while k < n and on[k]:
            px, py = xy[k, 0], xy[k, 1]
            last = k + 1 == n or not on[k + 1]
            if last or (px - lx) ** 2 + (py - ly) ** 2 >= min_step * min_step:
                lx, ly = px, py
                i_lo, i_hi = _disc_rows(y0, res, ny, py, r)
                row_min = min(row_min, i_lo)
                row_max = max(row_max, i_hi)
                for i in range(i_lo, i_hi + 1):
                    j_lo, j_hi = _row_span(x0, y0, res, nx, px, py, r, i)
                    if j_lo > j_hi:
                        continue
                    a, b = run_lo[i], run_hi[i]  # the row's open run: merge, or flush it and start anew
                    if b >= a and j_lo <= b + 1 and j_hi >= a - 1:
                        run_lo[i], run_hi[i] = min(a, j_lo), max(b, j_hi)
                    else:
                        if b >= a:
                            _flush(nx, i, a, b, counts, mark, pid, index)
                        run_lo[i], run_hi[i] = j_lo, j_hi
                m = k if last or skip > 0 else straight_end(xy, on, k, tol)
                skip -= 1
                qx, qy = xy[m, 0], xy[m, 1]
                if m > k and (qx - px) ** 2 + (qy - py) ** 2 <= 4.0 * min_step * min_step:
                    skip = _STRAIGHT_RETRY_STEPS  # a bend: look for a straight stretch again a few discs on
                elif m > k:
                    i_lo, i_hi = capsule_rows(y0, res, ny, py, qy, r - tol)
                    row_min = min(row_min, i_lo)
                    row_max = max(row_max, i_hi)
                    for i in range(i_lo, i_hi + 1):
                        j_lo, j_hi = capsule_span(x0, y0, res, nx, px, py, qx, qy, r - tol, i)
                        if j_lo > j_hi:
                            continue
                        a, b = run_lo[i], run_hi[i]
                        if b >= a and j_lo <= b + 1 and j_hi >= a - 1:
                            run_lo[i], run_hi[i] = min(a, j_lo), max(b, j_hi)
                        else:
                            if b >= a:
                                _flush(nx, i, a, b, counts, mark, pid, index)
                            run_lo[i], run_hi[i] = j_lo, j_hi
                    k = m - 1  # the stretch's last sample is stamped as a disc next
                    lx, ly = np.inf, np.inf
            k += 1
        for i in range(max(row_min, 0), min(row_max, ny - 1) + 1):
            if run_hi[i] >= run_lo[i]:
                _flush(nx, i, run_lo[i], run_hi[i], counts, mark, pid, index)
            run_lo[i], run_hi[i] = 0, -1
    return pid


@njit
def _first_last(
    x0: float, y0: float, res: float, ny: int, nx: int, probes: FloatArray, r: float, first: IntArray,
    last: IntArray, index: IntArray,
) -> None:
    """``first[index[c]] = min k``, ``last[index[c]] = max k`` (cells with ``index[c] < 0``
    skipped) over the probes ``k`` whose disc covers cell c.

    Probes in order (reverse order for ``last``): per row, the span of each disc is
    merged into the row's current run while they overlap or adjoin; only the cells a
    span adds to the run can get a new extreme (every other cell of the run was reached
    by an earlier probe of the run), so each cell is visited about once per run."""
    m = probes.shape[0]
    run_lo = np.zeros(ny, dtype=np.int64)
    run_hi = np.full(ny, -1, dtype=np.int64)
    # each disc's row spans, computed once for both directions
    rows = np.empty((m, 2), dtype=np.int64)
    n_rows = 0
    for k in range(m):
        rows[k, 0], rows[k, 1] = _disc_rows(y0, res, ny, probes[k, 1], r)
        n_rows = max(n_rows, rows[k, 1] - rows[k, 0] + 1)
    spans = np.empty((m, max(n_rows, 0), 2), dtype=np.int64)
    for k in range(m):
        for i in range(rows[k, 0], rows[k, 1] + 1):
            spans[k, i - rows[k, 0], 0], spans[k, i - rows[k, 0], 1] = _row_span(
                x0, y0, res, nx, probes[k, 0], probes[k, 1], r, i)
    for direction in range(2):
        out = first if direction == 0 else last
        run_lo[:] = 0
        run_hi[:] = -1
        for step in range(m):
            k = step if direction == 0 else m - 1 - step
            i_lo, i_hi = rows[k, 0], rows[k, 1]
            for i in range(i_lo, i_hi + 1):
                j_lo, j_hi = spans[k, i - i_lo, 0], spans[k, i - i_lo, 1]
                if j_lo > j_hi:
                    continue
                if run_hi[i] >= run_lo[i] and j_lo <= run_hi[i] + 1 and j_hi >= run_lo[i] - 1:
                    a, b = run_lo[i], run_hi[i]
                    run_lo[i] = min(a, j_lo)
                    run_hi[i] = max(b, j_hi)
                else:
                    a, b = j_hi + 1, j_hi  # the whole span is new
                    run_lo[i], run_hi[i] = j_lo, j_hi
                for j in range(j_lo, min(a, j_hi + 1)):
                    c = index[i * nx + j]
                    if c >= 0:
                        out[c] = min(out[c], k) if direction == 0 else max(out[c], k)
                for j in range(max(b + 1, j_lo), j_hi + 1):
                    c = index[i * nx + j]
                    if c >= 0:
                        out[c] = min(out[c], k) if direction == 0 else max(out[c], k)


@njit
def _new_share(
    x0: float, y0: float, res: float, ny: int, nx: int, probes: FloatArray, r: float, sprayable: BoolArray,
    covered: BoolArray, out: FloatArray,
) -> None:
    """Per probe, the share of its disc's sprayable cells that are not covered: row prefix
    sums of both counts, so a disc costs one lookup per row."""
    _new_share_rows(x0, y0, res, ny, nx, probes, r, sprayable, covered, out, 0, ny - 1)


@njit
def _probe_rows(y0: float, res: float, ny: int, probes: FloatArray, r: float) -> tuple[int, int]:
    """The raster rows ``i_lo .. i_hi`` that the discs of radius ``r`` at ``probes`` reach."""
    i_lo, i_hi = ny, -1
    for k in range(probes.shape[0]):
        a, b = _disc_rows(y0, res, ny, probes[k, 1], r)
        i_lo, i_hi = min(i_lo, a), max(i_hi, b)
    return max(i_lo, 0), i_hi


@njit
def _new_share_rows(
    x0: float, y0: float, res: float, ny: int, nx: int, probes: FloatArray, r: float, sprayable: BoolArray,
    covered: BoolArray, out: FloatArray, i_lo: int, i_hi: int,
) -> None:
    """:func:`_new_share`, whose discs reach only rows ``i_lo .. i_hi`` (:func:`_probe_rows`):
    the prefix sums of those rows only (``covered`` is read there only)."""
    nr = max(i_hi - i_lo + 1, 0)
    p_sp = np.zeros((nr, nx + 1), dtype=np.int64)
    p_new = np.zeros((nr, nx + 1), dtype=np.int64)
    for u in range(nr):
        for j in range(nx):
            c = (i_lo + u) * nx + j
            p_sp[u, j + 1] = p_sp[u, j] + (1 if sprayable[c] else 0)
            p_new[u, j + 1] = p_new[u, j] + (1 if sprayable[c] and not covered[c] else 0)
    for k in range(probes.shape[0]):
        px, py = probes[k, 0], probes[k, 1]
        n_sp = 0
        n_new = 0
        d_lo, d_hi = _disc_rows(y0, res, ny, py, r)
        for i in range(d_lo, d_hi + 1):
            j_lo, j_hi = _row_span(x0, y0, res, nx, px, py, r, i)
            if j_lo <= j_hi:
                n_sp += p_sp[i - i_lo, j_hi + 1] - p_sp[i - i_lo, j_lo]
                n_new += p_new[i - i_lo, j_hi + 1] - p_new[i - i_lo, j_lo]
        out[k] = n_new / n_sp if n_sp > 0 else 0.0


def _geometry(grid: CoverageGrid) -> tuple[float, float, float, int, int]:
    return grid.x0_m, grid.y0_m, grid.resolution_m, grid.shape[0], grid.shape[1]


def pass_counts(
    grid: CoverageGrid, xy_m: FloatArray, on: BoolArray, radius_m: float, index: IntArray | None = None,
    mark: IntArray | None = None, pid: int = 0, size: int | None = None,
) -> IntArray:
    """Number of passes (valve-on runs) of one track covering each cell (flat), or, with a
    cell ``index`` (-1: not counted), each counted cell (``size`` of them); see
    :func:`stamp_passes` for ``mark`` and ``pid``."""
    return stamp_passes(grid, xy_m, on, radius_m, index, mark, pid, size)[0]


def stamp_passes(
    grid: CoverageGrid, xy_m: FloatArray, on: BoolArray, radius_m: float, index: IntArray | None = None,
    mark: IntArray | None = None, pid: int = 0, size: int | None = None,
) -> tuple[IntArray, int]:
    """:func:`pass_counts` and the last pass id used. A caller stamping many tracks on one
    raster passes its ``mark`` array (one int per cell, all <= ``pid``) and the id the
    previous call returned, so nothing is reallocated."""
    n_cells = grid.shape[0] * grid.shape[1]
    if index is None:
        index = np.arange(n_cells, dtype=np.int64)
        size = n_cells
    counts = np.zeros(n_cells if size is None else size, dtype=np.int64)
    if mark is None:
        mark = np.zeros(n_cells, dtype=np.int64)
    last = _stamp_passes(*_geometry(grid), np.ascontiguousarray(xy_m[:, :2], dtype=np.float64),
                         np.ascontiguousarray(on, dtype=np.bool_), radius_m, grid.resolution_m, counts, mark, pid,
                         index)
    return counts, int(last)


def first_last_probe(
    grid: CoverageGrid, probes_xy_m: FloatArray, radius_m: float, index: IntArray | None = None,
    size: int | None = None,
) -> tuple[IntArray, IntArray]:
    """First and last probe whose disc covers each cell (flat; or each cell of ``index``, as
    :func:`pass_counts`) (``M`` and -1 for none)."""
    m = probes_xy_m.shape[0]
    n_cells = grid.shape[0] * grid.shape[1]
    if index is None:
        index = np.arange(n_cells, dtype=np.int64)
        size = n_cells
    first = np.full(n_cells if size is None else size, m, dtype=np.int64)
    last = np.full(first.shape[0], -1, dtype=np.int64)
    _first_last(*_geometry(grid), np.ascontiguousarray(probes_xy_m[:, :2], dtype=np.float64), radius_m, first, last,
                index)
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
def _best_stretch(
    c0: IntArray, c1: IntArray, n1: int, n2: int, no_gap: int, m: int, min_gap: int, min_piece_start: int,
    min_piece_end: int,
) -> tuple[int, int]:
    _cumsum2(c0)  # c[F, L] = #{f <= F, lp <= L}
    _cumsum2(c1)
    top = m + 1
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


@njit
def _tallies(m: int) -> tuple[IntArray, IntArray, IntArray]:
    """Empty tallies of a stretch search over ``m`` probes: c0, c1 and the counts (see :func:`_tally`)."""
    size = m + 2
    return np.zeros((size, size), dtype=np.int64), np.zeros((size, size), dtype=np.int64), np.zeros(3, dtype=np.int64)


@njit
def _tally(c0: IntArray, c1: IntArray, counts: IntArray, other: int, f: int, lp: int, m: int) -> None:
    """One cell into the tallies of a stretch search. ``other``: its passes by the other drones;
    pass 1 covers it iff ``f <= a``, pass 2 iff ``lp > b``. ``counts``: cells with one other pass,
    with two or more, and covered whatever the gap."""
    covered = f <= m or lp == m + 1
    if other >= 2:
        counts[1] += 1
        counts[2] += 1
    elif other == 1:
        counts[0] += 1
        c1[f, lp] += 1
        if covered:
            counts[2] += 1
    else:
        c0[f, lp] += 1
        if not covered:
            counts[2] += 1


@njit
def best_gap_kernel(
    other: IntArray, pre: BoolArray, post: BoolArray, first: IntArray, last: IntArray, m: int, min_gap: int,
    min_piece_start: int, min_piece_end: int,
) -> tuple[int, int]:
    """The loop form of :func:`agri_formation.section.best_gap` (same arguments and result)."""
    c0, c1, counts = _tallies(m)
    for c in range(other.shape[0]):
        _tally(c0, c1, counts, other[c], 0 if pre[c] else first[c] + 1, m + 1 if post[c] else last[c] + 1, m)
    return _best_stretch(c0, c1, counts[0], counts[1], counts[2], m, min_gap, min_piece_start, min_piece_end)


@njit
def best_gap_parts_kernel(
    total: IntArray, own: IntArray, rest: IntArray, pre: IntArray, post: IntArray, first: IntArray,
    last: IntArray, m: int, min_gap: int, min_piece_start: int, min_piece_end: int,
) -> tuple[int, int]:
    """:func:`best_gap_kernel` of ``other = total - own + rest``, ``pre > 0``, ``post > 0``
    (pass counts per cell), without those vectors."""
    c0, c1, counts = _tallies(m)
    for c in range(total.shape[0]):
        _tally(c0, c1, counts, total[c] - own[c] + rest[c], 0 if pre[c] > 0 else first[c] + 1,
               m + 1 if post[c] > 0 else last[c] + 1, m)
    return _best_stretch(c0, c1, counts[0], counts[1], counts[2], m, min_gap, min_piece_start, min_piece_end)


@njit
def miscount_kernel(total: IntArray, own: IntArray, new: IntArray) -> int:
    """Cells whose count ``total - own + new`` is not exactly one (over- or under-sprayed)."""
    bad = 0
    for c in range(total.shape[0]):
        if total[c] - own[c] + new[c] != 1:
            bad += 1
    return bad

"""Section control of one window in one numba kernel: the per-sample rule, then the
stretch descent (:mod:`agri_formation.section` describes both).

:func:`agri_formation.section_descent.window_kernel` (this module's rule, then
:func:`agri_formation.section_descent.descend`) is
:func:`agri_formation.section.window_reference` (the Python form it replaced, kept for the
tests) step for step: the same stampings
(:func:`agri_formation.raster_kernels._stamp_passes`), probes, shares, first/last
probes, stretch searches and acceptance tests in the same order, so the valve flags
are identical. What it saves is the glue between those kernels (copies, masks and
memo keys per search, ~70 calls per window on the paper's field); a pass that the
reference took from its memo is stamped again here (a few tens of microseconds).

The probes (:func:`probes_kernel`) use IEEE arithmetic (:func:`agri_common.jit.jit`):
``floor(ell / step)`` must round as numpy's does.
"""

# ruff: noqa: PLR0917  (numba kernels take positional arguments only)
from __future__ import annotations

import math

import numpy as np

from agri_common.jit import jit
from agri_common.types import BoolArray, FloatArray, IntArray
from agri_formation.raster_kernels import _new_share_rows, _probe_rows, _stamp_passes


@jit
def probes_kernel(xy: FloatArray, step: float) -> tuple[FloatArray, IntArray]:
    """:func:`agri_formation.section._probes`: the samples about ``step`` of path apart (the
    first always) and, per sample, its probe (``np.hypot``, a sequential ``cumsum``)."""
    m = xy.shape[0]
    keep = np.zeros(m, dtype=np.bool_)
    probe_of = np.empty(m, dtype=np.int64)
    ell = 0.0
    prev = 0.0  # floor(0 / step)
    count = 0
    for k in range(m):
        if k > 0:
            ell += math.hypot(xy[k, 0] - xy[k - 1, 0], xy[k, 1] - xy[k - 1, 1])
        f = math.floor(ell / step)
        keep[k] = k == 0 or f - prev > 0.0
        prev = f
        if keep[k]:
            count += 1
        probe_of[k] = count - 1
    probes = np.empty((count, 2))
    t = 0
    for k in range(m):
        if keep[k]:
            probes[t, 0], probes[t, 1] = xy[k, 0], xy[k, 1]
            t += 1
    return probes, probe_of


@jit
def _run_around(spray_row: BoolArray, d0: int, d1: int) -> tuple[int, int]:
    """:func:`agri_formation.section._run_around`."""
    r0 = 0
    for k in range(d0 - 1, -1, -1):
        if not spray_row[k]:
            r0 = k + 1
            break
    r1 = spray_row.shape[0]
    for k in range(d1, spray_row.shape[0]):
        if not spray_row[k]:
            r1 = k
            break
    return r0, r1


@jit
def _row_starts(cells: IntArray, ny: int, nx: int) -> IntArray:
    """``out[i]``: the first sprayable cell of raster row ``i`` or after (``cells`` is row-major
    and sorted, so the sprayable cells of rows ``i0 .. i1`` are ``out[i0] .. out[i1 + 1] - 1``)."""
    out = np.zeros(ny + 1, dtype=np.int64)
    for q in range(cells.shape[0]):
        out[cells[q] // nx + 1] += 1
    for i in range(ny):
        out[i + 1] += out[i]
    return out


@jit
def _band(y0: float, res: float, ny: int, xy_i: FloatArray, on: BoolArray, m: int, r: float,
          row_starts: IntArray) -> tuple[int, int]:
    """The sprayable cells ``q0 <= q < q1`` of the raster rows that discs of radius ``r`` at the
    samples ``k < m`` with ``on[k]`` can reach (every cell a stamp of them covers); (0, 0): none."""
    y_lo, y_hi = math.inf, -math.inf
    for k in range(m):
        if on[k]:
            y_lo, y_hi = min(y_lo, xy_i[k, 1]), max(y_hi, xy_i[k, 1])
    if y_lo > y_hi:
        return 0, 0
    # one row more each side: the stamps' kernels round with fast-math
    i_lo = max(math.ceil((y_lo - r - y0) / res - 0.5) - 1, 0)
    i_hi = min(math.floor((y_hi + r - y0) / res - 0.5) + 1, ny - 1)
    if i_lo > i_hi:
        return 0, 0
    return row_starts[i_lo], row_starts[i_hi + 1]


@jit
def _stamp_band(
    x0: float, y0: float, res: float, ny: int, nx: int, xy_i: FloatArray, flags_i: BoolArray, near_i: BoolArray,
    lo: int, hi: int, r: float, on: BoolArray, counts: IntArray, mark: IntArray, pid: int, index: IntArray,
    row_starts: IntArray, step: float,
) -> tuple[int, int, int]:
    """The passes of ``flags_i & near_i`` on the samples ``lo <= k < hi`` into ``counts``, zeroing
    and returning only the band of sprayable cells ``q0 .. q1 - 1`` (:func:`_band`) that its
    discs can reach (no count is written outside it). Returns (pid, q0, q1)."""
    for k in range(lo, hi):
        on[k - lo] = flags_i[k] and near_i[k]
    q0, q1 = _band(y0, res, ny, xy_i[lo:hi], on, hi - lo, r, row_starts)
    for q in range(q0, q1):
        counts[q] = 0
    pid = _stamp_passes(x0, y0, res, ny, nx, xy_i[lo:hi], on[:hi - lo], r, step, counts, mark, pid, index)
    return pid, q0, q1


@jit
def _rule(
    x0: float, y0: float, res: float, ny: int, nx: int, xy: FloatArray, flags: BoolArray, cand: BoolArray,
    near: BoolArray, index: IntArray, cells: IntArray, r: float, min_new_fraction: float, mark: IntArray,
    row_starts: IntArray,
) -> int:
    """The per-sample rule (:func:`agri_formation.section.fraction_rule`) on ``flags``; returns
    the last pass id. Each stamp is zeroed and read on its band of rows only
    (:func:`_stamp_band`), and the shares are summed over the rows the probes' discs reach."""
    n, w = flags.shape
    n_cells, n_sp = index.shape[0], cells.shape[0]
    pid = 0
    on = np.empty(w, dtype=np.bool_)
    row = np.empty(w, dtype=np.bool_)
    counts = np.zeros(n_sp, dtype=np.int64)
    lane_cov = np.zeros((n, n_cells), dtype=np.bool_)  # each drone's lane passes, flat
    lanes = np.zeros(n_cells, dtype=np.int64)  # how many drones' lanes cover each cell
    for i in range(n):
        for k in range(w):
            row[k] = flags[i, k] and not cand[i, k]
        pid, q0, q1 = _stamp_band(x0, y0, res, ny, nx, xy[i], row, near[i], 0, w, r, on, counts, mark, pid, index,
                                  row_starts, res)
        for c in range(q0, q1):
            if counts[c] > 0:
                lane_cov[i, cells[c]] = True
                lanes[cells[c]] += 1
    committed = np.zeros(n_cells, dtype=np.bool_)
    sprayable = np.empty(n_cells, dtype=np.bool_)
    for c in range(n_cells):
        sprayable[c] = index[c] >= 0
    covered = np.empty(n_cells, dtype=np.bool_)
    pts = np.empty((w, 2))
    idx = np.empty(w, dtype=np.int64)
    last_cand = -1
    for i in range(n):
        for k in range(w):
            if cand[i, k]:
                last_cand = i
                break
    for i in range(n):
        m = 0
        for k in range(w):
            if cand[i, k]:
                idx[m] = k
                pts[m, 0], pts[m, 1] = xy[i, k, 0], xy[i, k, 1]
                m += 1
        if m == 0:
            continue
        probes, probe_of = probes_kernel(pts[:m], res)
        i_lo, i_hi = _probe_rows(y0, res, ny, probes, r)
        for c in range(i_lo * nx, (i_hi + 1) * nx):  # _new_share reads these rows only
            covered[c] = committed[c] or lanes[c] - lane_cov[i, c] > 0
        share = np.zeros(probes.shape[0])
        _new_share_rows(x0, y0, res, ny, nx, probes, r, sprayable, covered, share, i_lo, i_hi)
        for t in range(m):
            flags[i, idx[t]] = share[probe_of[t]] >= min_new_fraction
        if i == last_cand:  # no later drone reads the committed cells
            break
        for k in range(w):
            row[k] = flags[i, k] and cand[i, k]
        pid, q0, q1 = _stamp_band(x0, y0, res, ny, nx, xy[i], row, near[i], 0, w, r, on, counts, mark, pid, index,
                                  row_starts, res)
        for c in range(q0, q1):
            if counts[c] > 0:
                committed[cells[c]] = True
    return pid


@jit
def _detours(cand: BoolArray) -> IntArray:
    """The runs of ``cand``, drone by drone, as rows (drone, start, stop)."""
    n, w = cand.shape
    out = np.empty((n * (w // 2 + 1), 3), dtype=np.int64)
    t = 0
    for i in range(n):
        k = 0
        while k < w:
            if not cand[i, k]:
                k += 1
                continue
            d0 = k
            while k < w and cand[i, k]:
                k += 1
            out[t, 0], out[t, 1], out[t, 2] = i, d0, k
            t += 1
    return out[:t]

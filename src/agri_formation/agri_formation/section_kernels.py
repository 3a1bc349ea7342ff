"""Section control of one window in one numba kernel: the per-sample rule, then the
stretch descent (:mod:`agri_formation.section` describes both).

:func:`window_kernel` is :func:`agri_formation.section._window_reference` (the Python
form it replaced, kept for the tests) step for step: the same stampings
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
from agri_formation.raster_kernels import (
    _best_stretch,
    _first_last,
    _new_share_rows,
    _probe_rows,
    _stamp_passes,
    _tallies,
    _tally,
)

REACH_STEP_M = 0.6
"""Disc step of a detour run's reach (m): discs of radius ``r + res + REACH_STEP_M`` every
``REACH_STEP_M`` of path hold every disc of radius ``r`` at a sample of the run (a sample is
less than a step from the disc before it) with ``res`` to spare; the reach only has to be a
superset (:func:`_descend`), and fewer discs cost less than the wider band's cells."""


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
def _stamp_run(
    x0: float, y0: float, res: float, ny: int, nx: int, xy_i: FloatArray, flags_i: BoolArray, near_i: BoolArray,
    lo: int, hi: int, r: float, on: BoolArray, counts: IntArray, cells: IntArray, mark: IntArray, pid: int,
    index: IntArray,
) -> int:
    """The passes of ``flags_i & near_i`` on the samples ``lo <= k < hi`` into ``counts``, zeroing only ``cells``
    (the cells a detour's run can reach, which hold every cell these discs cover; no other
    entry of ``counts`` is read). Only the samples of the range are visited: a pass is the
    same run of samples, so the counts are those of a stamp of all the samples on ``cells``."""
    for q in range(cells.shape[0]):
        counts[cells[q]] = 0
    for k in range(lo, hi):
        on[k - lo] = flags_i[k] and near_i[k]
    return _stamp_passes(x0, y0, res, ny, nx, xy_i[lo:hi], on[:hi - lo], r, res, counts, mark, pid, index)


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


@jit
def _gap_on_cells(
    total: IntArray, own_run: IntArray, pre: IntArray, post: IntArray, first: IntArray, last: IntArray,
    cells: IntArray, m: int, min_gap: int, min_piece_start: int, min_piece_end: int,
) -> tuple[int, int]:
    """:func:`agri_formation.raster_kernels.best_gap_parts_kernel` with ``rest = own - own_run``
    (the drone's passes outside its run around the detour), over the ``cells`` its run can
    reach: every other cell has no pass of the run (``pre``, ``post`` zero, no probe), so it
    adds the same count to every stretch and to none, and the best stretch is the same."""
    c0, c1, counts = _tallies(m)
    for q in range(cells.shape[0]):
        c = cells[q]
        _tally(c0, c1, counts, total[c] - own_run[c], 0 if pre[c] > 0 else first[c] + 1,
               m + 1 if post[c] > 0 else last[c] + 1, m)
    return _best_stretch(c0, c1, counts[0], counts[1], counts[2], m, min_gap, min_piece_start, min_piece_end)


@jit
def _descend(
    x0: float, y0: float, res: float, ny: int, nx: int, xy: FloatArray, flags: BoolArray, spray: BoolArray,
    cand: BoolArray, near: BoolArray, index: IntArray, n_sp: int, r: float, n_min: int, rounds: int, mark: IntArray,
    pid: int, row_starts: IntArray,
) -> None:
    """The stretch descent (``descend`` of :func:`agri_formation.section.window_reference`) on ``flags``.

    A detour's run (the drone's spray-on run around it) is a set of whole passes: a trial
    stretch changes only that run's passes, so only the cells the run can reach (a superset:
    :data:`REACH_STEP_M`) are counted, and the other passes are ``total - own_run``; the
    searches and acceptance tests are the whole window's. An accepted stretch's trial stamp
    is its run's stamp from then on (its lead-in and lead-out are unchanged); a detour whose
    drone took no stretch and whose reach's totals did not change since its last search is not
    searched again (it would find and decide the same)."""
    n, w = flags.shape
    on = np.empty(w, dtype=np.bool_)
    new_c = np.empty(n_sp, dtype=np.int64)
    total = np.zeros(n_sp, dtype=np.int64)
    for i in range(n):
        pid, q0, q1 = _stamp_band(x0, y0, res, ny, nx, xy[i], flags[i], near[i], 0, w, r, on, new_c, mark, pid,
                                  index, row_starts, res)
        for c in range(q0, q1):
            total[c] += new_c[c]
    det = _detours(cand)
    n_det = det.shape[0]
    # Per detour (once): its run, the cells that run can reach, its probes and the first/last
    # probe per cell; and the run's own / pre / post stamps, which depend only on its drone's
    # flags: kept with the drone's version (the count of its accepted stretches).
    m_of = np.full(n_det, -1, dtype=np.int64)
    run = np.empty((n_det, 2), dtype=np.int64)
    reach = np.empty((n_det, n_sp), dtype=np.int64)
    reach_n = np.zeros(n_det, dtype=np.int64)
    first = np.empty((n_det, n_sp), dtype=np.int64)
    last = np.empty((n_det, n_sp), dtype=np.int64)
    probe_at = np.empty((n_det, w), dtype=np.int64)
    own_run = np.empty((n_det, n_sp), dtype=np.int64)
    pre = np.empty((n_det, n_sp), dtype=np.int64)
    post = np.empty((n_det, n_sp), dtype=np.int64)
    stamped_at = np.full(n_det, -1, dtype=np.int64)
    version = np.zeros(n, dtype=np.int64)
    searched = np.full(n_det, -1, dtype=np.int64)
    searched_version = np.full(n_det, -1, dtype=np.int64)  # its drone's version at its last search
    changed_at = np.full(n_sp, -1, dtype=np.int64)  # the last accepted stretch that changed a cell's total
    trial = np.empty(w, dtype=np.bool_)
    accepted = 0
    for _ in range(rounds):
        changed = False
        for t in range(n_det):
            i, d0, d1 = det[t, 0], det[t, 1], det[t, 2]
            if searched[t] == accepted:
                continue
            if searched_version[t] == version[i]:
                # The search reads only its drone's run and the totals on its reach: if neither has
                # changed since its last search, it would find the same stretch and decide the same.
                stale = False
                for q in range(reach_n[t]):
                    stale = stale or changed_at[reach[t, q]] > searched[t]
                if not stale:
                    searched[t] = accepted
                    continue
            searched[t] = accepted
            searched_version[t] = version[i]
            if m_of[t] < 0:
                r0, r1 = _run_around(spray[i], d0, d1)
                run[t, 0], run[t, 1] = r0, r1
                pid, q0, q1 = _stamp_band(x0, y0, res, ny, nx, xy[i], spray[i], near[i], r0, r1,
                                          r + res + REACH_STEP_M, on, new_c, mark, pid, index, row_starts,
                                          REACH_STEP_M)
                probes, probe_of = probes_kernel(xy[i, d0:d1], res)
                m_of[t] = probes.shape[0]
                for c in range(q0, q1):  # first/last are read on the reach only (a superset of the probes' discs)
                    if new_c[c] > 0:
                        reach[t, reach_n[t]] = c
                        reach_n[t] += 1
                        first[t, c] = probes.shape[0]
                        last[t, c] = -1
                _first_last(x0, y0, res, ny, nx, probes, r, first[t], last[t], index)
                for k in range(d1 - d0):
                    probe_at[t, k] = probe_of[k]
            r0, r1 = run[t, 0], run[t, 1]
            cells = reach[t, :reach_n[t]]
            if stamped_at[t] != version[i]:
                stamped_at[t] = version[i]
                pid = _stamp_run(x0, y0, res, ny, nx, xy[i], flags[i], near[i], r0, r1, r, on, own_run[t], cells,
                                 mark, pid, index)
                pid = _stamp_run(x0, y0, res, ny, nx, xy[i], flags[i], near[i], r0, d0, r, on, pre[t], cells, mark,
                                 pid, index)
                pid = _stamp_run(x0, y0, res, ny, nx, xy[i], flags[i], near[i], d1, r1, r, on, post[t], cells, mark,
                                 pid, index)
            m = m_of[t]
            a, b = _gap_on_cells(total, own_run[t], pre[t], post[t], first[t], last[t], cells, m, n_min,
                                 0 if d0 > r0 else n_min, 0 if r1 > d1 else n_min)
            for k in range(r0, r1):  # the trial differs from the flags on d0..d1 only; stamped on r0..r1
                trial[k] = flags[i, k]
            same = True
            for k in range(d0, d1):
                p = probe_at[t, k - d0]
                trial[k] = spray[i, k] and (p < a or p >= b)
                same = same and trial[k] == flags[i, k]
            if same:
                continue
            pid = _stamp_run(x0, y0, res, ny, nx, xy[i], trial, near[i], r0, r1, r, on, new_c, cells, mark, pid, index)
            # Mis-sprayed cells with the trial run against now (equal outside the run's reach).
            bad_new, bad_now = 0, 0
            for q in range(cells.shape[0]):
                c = cells[q]
                if total[c] - own_run[t, c] + new_c[c] != 1:
                    bad_new += 1
                if total[c] != 1:
                    bad_now += 1
            if bad_new < bad_now:
                for k in range(d0, d1):
                    flags[i, k] = trial[k]
                accepted += 1
                for q in range(cells.shape[0]):
                    c = cells[q]
                    if new_c[c] != own_run[t, c]:
                        total[c] += new_c[c] - own_run[t, c]
                        own_run[t, c] = new_c[c]  # the run's stamp now; its pre and post are unchanged
                        changed_at[c] = accepted
                changed = True
                version[i] += 1
                stamped_at[t] = version[i]
                searched[t] = accepted
        if not changed:
            break


def window_kernel(
    x0: float, y0: float, res: float, ny: int, nx: int, xy: FloatArray, flags: BoolArray, spray: BoolArray,
    cand: BoolArray, near: BoolArray, index: IntArray, cells: IntArray, r: float, min_new_fraction: float,
    n_min: int, rounds: int,
) -> None:
    """Valve flags of one window's samples into ``flags`` (n, W), which holds the base flags.

    ``xy`` (n, W, 2) the drones' samples in the window, ``spray`` the base flags near the
    window, ``cand`` the detouring samples decided here, ``near`` the samples whose discs
    can reach the window's raster; ``index`` maps a flat cell to its sprayable cell (-1:
    none) and ``cells`` a sprayable cell back to its flat cell. Two kernels called from
    Python (a kernel calling both would compile both again, ~2 s more at build time)."""
    mark = np.zeros(index.shape[0], dtype=np.int64)
    row_starts = _row_starts(cells, ny, nx)
    pid = _rule(x0, y0, res, ny, nx, xy, flags, cand, near, index, cells, r, min_new_fraction, mark, row_starts)
    _descend(x0, y0, res, ny, nx, xy, flags, spray, cand, near, index, cells.shape[0], r, n_min, rounds, mark, pid,
             row_starts)

"""The stretch descent of section control (``descend`` of
:func:`agri_formation.section.window_reference`) in one numba kernel, :func:`descend`.

A detour's run (the drone's spray-on run around it) is a set of whole passes: a trial
stretch changes only that run's passes, so only the cells the run can reach (its *reach*,
a superset: :data:`REACH_STEP_M`) are counted, and the other passes are ``total - own_run``;
the searches and acceptance tests are the whole window's.

Every per-detour vector (its first/last probe, the run's own, lead-in and lead-out stamps,
a trial's stamp) is local to its reach: the detours' vectors are one flat array each,
detour ``t`` at ``off[t] .. off[t + 1] - 1`` (``reach`` there: the sprayable cells, in
order), and a stamp writes them through a flat-cell -> local-position map (``loc``) set
for the detour while it is stamped. The run's own stamp is taken from the window's initial
stamps (:func:`_prepare`), which stamp each drone run by run (a pass never crosses the ends of a run, where
the drone's valve is off). A stamp into a local vector is written out where it is used
(zero the vector, set the samples' flags, :func:`agri_formation.raster_kernels._stamp_passes`):
numba optimises a callee again in every kernel that links it, and the stamps are the costly
ones to build.
"""

# ruff: noqa: PLR0917  (numba kernels take positional arguments only)
from __future__ import annotations

import numpy as np

from agri_common.jit import jit
from agri_common.types import BoolArray, FloatArray, IntArray
from agri_formation.raster_kernels import _best_stretch, _first_last, _stamp_passes, _tallies, _tally
from agri_formation.section_kernels import _detours, _rule, _run_around, _stamp_band, probes_kernel

REACH_STEP_M = 0.6
"""Disc step of a detour run's reach (m): discs of radius ``r + res + REACH_STEP_M`` every
``REACH_STEP_M`` of path hold every disc of radius ``r`` at a sample of the run (a sample is
less than a step from the disc before it) with ``res`` to spare; the reach only has to be a
superset, and fewer discs cost less than the wider band's cells."""


@jit
def _set_loc(loc: IntArray, cells: IntArray, reach: IntArray, on: bool) -> None:
    """Map the flat cells of a reach (``reach``: sprayable ids) to their positions in it, or back to -1."""
    for q in range(reach.shape[0]):
        loc[cells[reach[q]]] = q if on else -1


@jit
def _gap_local(
    total: IntArray, reach: IntArray, own: IntArray, pre: IntArray, post: IntArray, first: IntArray,
    last: IntArray, m: int, min_gap: int, min_piece_start: int, min_piece_end: int,
) -> tuple[int, int]:
    """:func:`agri_formation.raster_kernels.best_gap_parts_kernel` with ``rest = own - own_run``
    over one reach (local vectors): every other cell has no pass of the run (``pre``, ``post``
    zero, no probe), so it adds the same count to every stretch and to none, and the best
    stretch is the same."""
    c0, c1, counts = _tallies(m)
    for q in range(reach.shape[0]):
        _tally(c0, c1, counts, total[reach[q]] - own[q], 0 if pre[q] > 0 else first[q] + 1,
               m + 1 if post[q] > 0 else last[q] + 1, m)
    return _best_stretch(c0, c1, counts[0], counts[1], counts[2], m, min_gap, min_piece_start, min_piece_end)


@jit
def _prepare(
    x0: float, y0: float, res: float, ny: int, nx: int, xy: FloatArray, flags: BoolArray, spray: BoolArray,
    cand: BoolArray, near: BoolArray, index: IntArray, n_sp: int, r: float, mark: IntArray, pid: int,
    row_starts: IntArray,
) -> tuple[IntArray, IntArray, IntArray, IntArray, IntArray, IntArray, int]:
    """The descent's start: the detours (drone, start, stop) and their runs; per detour its
    run's reach (the sprayable cells that discs of radius ``r + res + REACH_STEP_M`` every
    ``REACH_STEP_M`` along the run's spray-on samples cover), ascending, as one flat array with
    offsets; every drone's passes (``total``), stamped run by run (a detour's run alone, so that
    its stamp on the reach is the detour's ``own``: every detour of the run gets it); and the
    last pass id. (One kernel called from Python: numba optimises a callee again in every
    kernel that links it, and the stamps are the costly ones to build.)"""
    n, w = flags.shape
    det = _detours(cand)
    n_det = det.shape[0]
    run = np.empty((n_det, 2), dtype=np.int64)
    for t in range(n_det):
        run[t, 0], run[t, 1] = _run_around(spray[det[t, 0]], det[t, 1], det[t, 2])
    on = np.empty(w, dtype=np.bool_)
    new_c = np.empty(n_sp, dtype=np.int64)
    off = np.zeros(n_det + 1, dtype=np.int64)
    out = np.empty(1 << 15, dtype=np.int64)
    for t in range(n_det):
        i = det[t, 0]
        pid, q0, q1 = _stamp_band(x0, y0, res, ny, nx, xy[i], spray[i], near[i], run[t, 0], run[t, 1],
                                  r + res + REACH_STEP_M, on, new_c, mark, pid, index, row_starts, REACH_STEP_M)
        m = off[t]
        if out.shape[0] < m + (q1 - q0):
            grown = np.empty(max(2 * out.shape[0], m + (q1 - q0)), dtype=np.int64)
            grown[:m] = out[:m]
            out = grown
        for q in range(q0, q1):
            if new_c[q] > 0:
                out[m] = q
                m += 1
        off[t + 1] = m
    reach = out[:off[n_det]].copy()
    own = np.empty(reach.shape[0], dtype=np.int64)
    total = np.zeros(n_sp, dtype=np.int64)
    t = 0
    for i in range(n):
        k = 0
        while k < w:
            # the next segment: up to the next detour run of drone i, or that run
            while t < n_det and (det[t, 0] < i or (det[t, 0] == i and run[t, 1] <= k)):
                t += 1
            if t < n_det and det[t, 0] == i and run[t, 0] <= k:
                hi = run[t, 1]
            elif t < n_det and det[t, 0] == i:
                hi = run[t, 0]
            else:
                hi = w
            pid, q0, q1 = _stamp_band(x0, y0, res, ny, nx, xy[i], flags[i], near[i], k, hi, r, on, new_c, mark, pid,
                                      index, row_starts, res)
            for c in range(q0, q1):
                total[c] += new_c[c]
            u = t
            while u < n_det and det[u, 0] == i and run[u, 0] == k and run[u, 1] == hi:
                for q in range(off[u], off[u + 1]):
                    c = reach[q]
                    own[q] = new_c[c] if q0 <= c < q1 else 0
                u += 1
            k = hi
    return det, run, reach, off, own, total, pid


@jit
def descend(
    x0: float, y0: float, res: float, ny: int, nx: int, xy: FloatArray, flags: BoolArray, spray: BoolArray,
    cand: BoolArray, near: BoolArray, index: IntArray, cells: IntArray, r: float, n_min: int, rounds: int,
    mark: IntArray, pid: int, row_starts: IntArray, det: IntArray, run: IntArray, reach: IntArray, off: IntArray,
    own: IntArray, total: IntArray,
) -> None:
    """The stretch descent on ``flags`` (see the module docstring), from :func:`_prepare`'s start.

    An accepted stretch's trial stamp is its run's stamp from then on (its lead-in and lead-out
    are unchanged); a detour whose drone took no stretch and whose reach's totals did not change
    since its last search is not searched again (it would find and decide the same)."""
    n, w = flags.shape
    n_sp = cells.shape[0]
    n_det = det.shape[0]
    size = reach.shape[0]
    first = np.empty(size, dtype=np.int64)
    last = np.empty(size, dtype=np.int64)
    pre = np.empty(size, dtype=np.int64)
    post = np.empty(size, dtype=np.int64)
    new_c = np.empty(size, dtype=np.int64)
    loc = np.full(index.shape[0], -1, dtype=np.int64)
    on = np.empty(w, dtype=np.bool_)
    m_of = np.full(n_det, -1, dtype=np.int64)
    probe_at = np.empty((n_det, w), dtype=np.int64)
    own_at = np.zeros(n_det, dtype=np.int64)  # the drone's version its own stamp is of (the initial: 0)
    prepost_at = np.full(n_det, -1, dtype=np.int64)  # ... its lead-in and lead-out stamps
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
            o0, o1 = off[t], off[t + 1]
            cells_t = reach[o0:o1]
            if searched[t] == accepted:
                continue
            if searched_version[t] == version[i]:
                # The search reads only its drone's run and the totals on its reach: if neither has
                # changed since its last search, it would find the same stretch and decide the same.
                stale = False
                for q in range(o1 - o0):
                    stale = stale or changed_at[cells_t[q]] > searched[t]
                if not stale:
                    searched[t] = accepted
                    continue
            searched[t] = accepted
            searched_version[t] = version[i]
            r0, r1 = run[t, 0], run[t, 1]
            _set_loc(loc, cells, cells_t, True)
            if m_of[t] < 0:
                probes, probe_of = probes_kernel(xy[i, d0:d1], res)
                m_of[t] = probes.shape[0]
                first[o0:o1] = probes.shape[0]
                last[o0:o1] = -1
                _first_last(x0, y0, res, ny, nx, probes, r, first[o0:o1], last[o0:o1], loc)
                for k in range(d1 - d0):
                    probe_at[t, k] = probe_of[k]
            if own_at[t] != version[i]:
                own_at[t] = version[i]
                own[o0:o1] = 0
                for k in range(r0, r1):
                    on[k - r0] = flags[i, k] and near[i, k]
                pid = _stamp_passes(x0, y0, res, ny, nx, xy[i, r0:r1], on[:r1 - r0], r, res, own[o0:o1], mark, pid,
                                    loc)
            if prepost_at[t] != version[i]:
                prepost_at[t] = version[i]
                pre[o0:o1] = 0
                for k in range(r0, d0):
                    on[k - r0] = flags[i, k] and near[i, k]
                pid = _stamp_passes(x0, y0, res, ny, nx, xy[i, r0:d0], on[:d0 - r0], r, res, pre[o0:o1], mark, pid,
                                    loc)
                post[o0:o1] = 0
                for k in range(d1, r1):
                    on[k - d1] = flags[i, k] and near[i, k]
                pid = _stamp_passes(x0, y0, res, ny, nx, xy[i, d1:r1], on[:r1 - d1], r, res, post[o0:o1], mark, pid,
                                    loc)
            m = m_of[t]
            a, b = _gap_local(total, cells_t, own[o0:o1], pre[o0:o1], post[o0:o1], first[o0:o1], last[o0:o1], m,
                              n_min, 0 if d0 > r0 else n_min, 0 if r1 > d1 else n_min)
            for k in range(r0, r1):  # the trial differs from the flags on d0..d1 only; stamped on r0..r1
                trial[k] = flags[i, k]
            same = True
            for k in range(d0, d1):
                p = probe_at[t, k - d0]
                trial[k] = spray[i, k] and (p < a or p >= b)
                same = same and trial[k] == flags[i, k]
            if same:
                _set_loc(loc, cells, cells_t, False)
                continue
            new_c[o0:o1] = 0
            for k in range(r0, r1):
                on[k - r0] = trial[k] and near[i, k]
            pid = _stamp_passes(x0, y0, res, ny, nx, xy[i, r0:r1], on[:r1 - r0], r, res, new_c[o0:o1], mark, pid,
                                loc)
            _set_loc(loc, cells, cells_t, False)
            # Mis-sprayed cells with the trial run against now (equal outside the run's reach).
            bad_new, bad_now = 0, 0
            for q in range(o1 - o0):
                tc = total[cells_t[q]]
                if tc - own[o0 + q] + new_c[o0 + q] != 1:
                    bad_new += 1
                if tc != 1:
                    bad_now += 1
            if bad_new < bad_now:
                for k in range(d0, d1):
                    flags[i, k] = trial[k]
                accepted += 1
                for q in range(o1 - o0):
                    c = cells_t[q]
                    if new_c[o0 + q] != own[o0 + q]:
                        total[c] += new_c[o0 + q] - own[o0 + q]
                        own[o0 + q] = new_c[o0 + q]  # the run's stamp now; its lead-in and lead-out are unchanged
                        changed_at[c] = accepted
                changed = True
                version[i] += 1
                own_at[t] = version[i]
                prepost_at[t] = version[i]
                searched[t] = accepted
        if not changed:
            break


def window_kernel(
    x0: float, y0: float, res: float, ny: int, nx: int, xy: FloatArray, flags: BoolArray, spray: BoolArray,
    cand: BoolArray, near: BoolArray, index: IntArray, cells: IntArray, row_starts: IntArray, r: float,
    min_new_fraction: float, n_min: int, rounds: int,
) -> None:
    """Valve flags of one window's samples into ``flags`` (n, W), which holds the base flags.

    ``xy`` (n, W, 2) the drones' samples in the window, ``spray`` the base flags near the
    window, ``cand`` the detouring samples decided here, ``near`` the samples whose discs
    can reach the window's raster; ``index`` maps a flat cell to its sprayable cell (-1:
    none), ``cells`` a sprayable cell back to its flat cell and ``row_starts`` the first
    sprayable cell of each row or after (:func:`agri_formation.section_kernels._row_starts`). Three kernels called from
    Python (a kernel calling them would compile them again, ~2 s more at build time each)."""
    mark = np.zeros(index.shape[0], dtype=np.int64)
    pid = _rule(x0, y0, res, ny, nx, xy, flags, cand, near, index, cells, r, min_new_fraction, mark, row_starts)
    det, run, reach, off, own, total, pid = _prepare(x0, y0, res, ny, nx, xy, flags, spray, cand, near, index,
                                                     cells.shape[0], r, mark, pid, row_starts)
    descend(x0, y0, res, ny, nx, xy, flags, spray, cand, near, index, cells, r, n_min, rounds, mark, pid, row_starts,
            det, run, reach, off, own, total)

"""Spray flags per drone, with section control of the detouring drones.

Base flag: the leader's phase is SPRAY and the drone's centre is over the field
(inside the boundary, outside no-spray zones). Section control decides the valve of
the detouring samples, window by window around the detours (merged where they
overlap), to leave the fewest mis-sprayed cells (over- plus under-sprayed, the
report's spray model) on a :data:`SEARCH_RESOLUTION_M` raster of the window:

1. Start: the per-sample rule (:func:`fraction_rule`): a detouring sample sprays
   when at least ``min_new_fraction`` of its disc's sprayable cells is ground that no
   other drone's lane and no earlier detour covers.
2. Descent, drone by drone and detour by detour (two rounds at most): the best single
   off stretch of the detour, or none, given everything else (:func:`best_gap`, exact
   on the raster), taken only when it lowers the window's count. (Starting from the
   valve on all along as well gave the same plans on both paper fields at twice the
   cost; from that start alone the simulation field ends at 0.66/0.30 %.)

Why whole stretches: with a disc sprayer a valve that goes off and on again within a
disc diameter makes the two passes overlap (the lens between the last disc before
and the first after), which counts as sprayed twice. An off stretch that straddles a
small obstacle puts that lens over the obstacle, where nothing counts, and the
round ends of the two passes reach into the ground beside it (a pole of the paper's
field-test field: 16 m^2 over-sprayed with the valve on, 3 m^2 with the stretch).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import shapely

from agri_common.coverage import CoverageGrid
from agri_common.field import Field
from agri_common.types import BoolArray, FloatArray, IntArray
from agri_formation.check_kernels import inside_convex_kernel
from agri_formation.checks import contains_xy, convex_ring
from agri_formation.lateral import runs
from agri_formation.raster_kernels import (
    best_gap_kernel,
    best_gap_parts_kernel,
    first_last_probe,
    miscount_kernel,
    new_share,
    stamp_passes,
)
from agri_formation.section_descent import window_kernel
from agri_formation.section_kernels import _row_starts
from agri_formation.window_raster import field_shapes, window_boxes, window_cells, window_lattice, window_masks

SEARCH_RESOLUTION_M = 0.2
"""Raster of the section-control search (m); the coverage report uses 0.1 m."""

_DESCENT_ROUNDS = 2


def base_spray(field: Field, xy_m: FloatArray, spray_phase: BoolArray) -> BoolArray:
    """(n, N) valve on: spray phase and centre over the field outside no-spray zones."""
    x, y = xy_m[..., 0], xy_m[..., 1]
    phase = np.asarray(spray_phase, dtype=np.bool_)
    convex = convex_ring(field.boundary)
    if convex is not None and not field.no_spray_zones and (phase.ndim == 1 or phase.shape[0] == 1):
        out = np.empty(x.shape, dtype=np.bool_)
        mask = np.ascontiguousarray(np.broadcast_to(phase.reshape(-1), x.shape))
        inside_convex_kernel(xy_m, mask, convex[0], convex[1], out)
        return out
    on = np.array(np.broadcast_to(phase, x.shape))
    sel = np.nonzero(on)
    inside = contains_xy(field.boundary, x[sel], y[sel])
    for zone in field.no_spray_zones:
        inside &= ~shapely.contains_xy(zone, x[sel], y[sel])
    on[sel] = inside
    return np.asarray(on, dtype=np.bool_)


def detour_windows(xy_m: FloatArray, detour: BoolArray, pad_m: float) -> list[tuple[float, float, float, float]]:
    """Bounding boxes (min_x, min_y, max_x, max_y) of the detour runs, padded, overlapping ones
    merged (:func:`agri_formation.window_raster.window_boxes`)."""
    boxes: list[list[float]] = window_boxes(np.ascontiguousarray(xy_m[..., :2], dtype=np.float64),
                                            np.ascontiguousarray(detour, dtype=np.bool_), pad_m, 0.0)[0].tolist()
    return [(b[0], b[1], b[2], b[3]) for b in boxes]


def best_gap(
    other: IntArray, pre: BoolArray, post: BoolArray, first: IntArray, last: IntArray, *, m: int,
    min_gap: int, min_piece_start: int, min_piece_end: int,
) -> tuple[int, int]:
    """The off stretch ``[a, b)`` of the ``m`` probes of a detour (``a == b``: none) with the
    fewest over- plus under-sprayed cells.

    Arrays are per sprayable cell: ``other`` the passes of everything else, ``pre`` and
    ``post`` whether the drone's own spray run before and after the detour covers it,
    ``first``/``last`` the first/last probe of the detour whose disc covers it (``m``/-1
    for none). With the stretch, the pass up to it covers a cell iff ``pre`` or
    ``first < a``, the pass after it iff ``post`` or ``last >= b``; so a 2-D histogram of
    the cells by (first, last) and its cumulative sums count every stretch at once.
    A stretch is at least ``min_gap`` probes long; an on piece at the detour's start
    (``a``) or end (``m - b``) is either empty or at least ``min_piece_*`` probes.
    """
    a, b = best_gap_kernel(np.ascontiguousarray(other, dtype=np.int64), np.ascontiguousarray(pre, dtype=np.bool_),
                           np.ascontiguousarray(post, dtype=np.bool_), np.ascontiguousarray(first, dtype=np.int64),
                           np.ascontiguousarray(last, dtype=np.int64), m, min_gap, min_piece_start, min_piece_end)
    return int(a), int(b)


def _probes(xy_m: FloatArray, step_m: float) -> tuple[FloatArray, IntArray]:
    """Samples about ``step_m`` of path apart (the first always) and, per sample, its probe."""
    ell = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(xy_m[:, :2], axis=0).T))))
    keep = np.concatenate(([True], np.diff(np.floor(ell / step_m)) > 0))
    return xy_m[keep], np.cumsum(keep) - 1


def fraction_rule(
    grid: CoverageGrid, sprayable: BoolArray, xy_m: FloatArray, lane_cov: list[BoolArray], cand: BoolArray, *,
    spray: BoolArray, radius_m: float, min_new_fraction: float, cov: Callable[[int, BoolArray], BoolArray],
) -> BoolArray:
    """Per-sample valve of the detouring samples ``cand``: on when at least ``min_new_fraction``
    of the disc's sprayable cells are covered neither by another drone's lane (``lane_cov``,
    flat masks) nor by a detour decided before (drones in index order)."""
    n = xy_m.shape[0]
    out = spray.copy()
    committed = np.zeros(sprayable.shape, dtype=np.bool_)
    for i in range(n):
        idx = np.flatnonzero(cand[i])
        if idx.size == 0:
            continue
        covered = committed.copy()
        for j in range(n):
            if j != i:
                covered |= lane_cov[j]
        probes, probe_of = _probes(xy_m[i, idx], grid.resolution_m)
        share = new_share(grid, probes, radius_m, sprayable, covered)
        out[i, idx] = (share >= min_new_fraction)[probe_of]
        committed |= cov(i, out[i] & cand[i])
    return out


def section_control(
    field: Field, xy_m: FloatArray, spray: BoolArray, detour: BoolArray, *, radius_m: float,
    min_new_fraction: float, min_run_m: float = 1.0,
) -> BoolArray:
    """(n, N) valve flags after section control of the ``detour`` samples (see the module docstring)."""
    out = spray.copy()
    cand_all = detour & spray
    res = SEARCH_RESOLUTION_M
    xy2 = np.ascontiguousarray(xy_m[..., :2], dtype=np.float64)
    # the windows and, per window, the samples of all drones that can reach it (the box grown by r)
    boxes, cols = window_boxes(xy2, cand_all, 2.0 * radius_m + res, radius_m)
    if boxes.shape[0] == 0:
        return out
    shapes = field_shapes(field)
    field_min, area = field.bounds_m[:2], field.area_m2  # shapely calls: once
    for u in range(boxes.shape[0]):
        box = boxes[u]
        x0, y0, ny, nx = window_lattice(field_min, res, (box[0], box[1], box[2], box[3]))
        in_field, excluded, cells, index, row_starts = window_cells(x0, y0, res, ny, nx, *shapes)
        grid = CoverageGrid(x0, y0, res, (ny, nx), in_field, excluded, area)
        reach = np.array([box[0] - radius_m, box[1] - radius_m, box[2] + radius_m, box[3] + radius_m])
        w0, w1 = int(cols[u, 0]), int(cols[u, 1])
        xy_w, near, cand, spray_near = window_masks(xy2, cand_all, spray, w0, w1, box, reach)
        out[:, w0:w1] = window_flags(grid, xy_w, out[:, w0:w1], spray_near, cand, near=near, radius_m=radius_m,
                                     min_new_fraction=min_new_fraction, min_run_m=min_run_m,
                                     raster_cells=(cells, index, row_starts))
    return out


def window_flags(
    grid: CoverageGrid, xy_m: FloatArray, out: BoolArray, spray: BoolArray, cand: BoolArray, *, near: BoolArray,
    radius_m: float, min_new_fraction: float, min_run_m: float,
    raster_cells: tuple[IntArray, IntArray, IntArray] | None = None,
) -> BoolArray:
    """Valve flags of one window's samples: the per-sample rule, then the stretch descent, in
    one kernel (:func:`agri_formation.section_descent.window_kernel`; the flags of
    :func:`window_reference`). ``raster_cells``: the grid's sprayable cells, flat cell ->
    sprayable index and row starts (:func:`agri_formation.window_raster.window_cells`), when
    the caller has them."""
    if raster_cells is None:
        sprayable = (grid.in_field & ~grid.excluded).ravel()
        sp_cells: IntArray = np.flatnonzero(sprayable).astype(np.int64)
        sp_index: IntArray = np.full(sprayable.shape[0], -1, dtype=np.int64)  # flat cell -> sprayable cell
        sp_index[sp_cells] = np.arange(sp_cells.shape[0])
        raster_cells = (sp_cells, sp_index, _row_starts(sp_cells, grid.shape[0], grid.shape[1]))
    cells, index, row_starts = raster_cells
    flags = np.array(out, dtype=np.bool_, order="C")
    window_kernel(grid.x0_m, grid.y0_m, grid.resolution_m, grid.shape[0], grid.shape[1],
                  np.ascontiguousarray(xy_m[..., :2], dtype=np.float64), flags,
                  np.ascontiguousarray(spray, dtype=np.bool_), np.ascontiguousarray(cand, dtype=np.bool_),
                  np.ascontiguousarray(near, dtype=np.bool_), index, cells, row_starts, radius_m, min_new_fraction,
                  int(np.ceil(min_run_m / grid.resolution_m)), _DESCENT_ROUNDS)
    return flags


def window_reference(
    grid: CoverageGrid, xy_m: FloatArray, out: BoolArray, spray: BoolArray, cand: BoolArray, *, near: BoolArray,
    radius_m: float, min_new_fraction: float, min_run_m: float,
    raster_cells: tuple[IntArray, IntArray, IntArray] | None = None,
) -> BoolArray:
    """Valve flags of one window's samples: the per-sample rule, then the stretch descent
    (``raster_cells``: unused, :func:`window_flags`' hint)."""
    n = xy_m.shape[0]
    sprayable = (grid.in_field & ~grid.excluded).ravel()
    n_sp = int(np.count_nonzero(sprayable))
    index = np.full(sprayable.shape[0], -1, dtype=np.int64)  # flat cell -> sprayable cell
    index[sprayable] = np.arange(n_sp)
    mark = np.zeros(sprayable.shape[0], dtype=np.int64)
    pid = [0]
    res = grid.resolution_m
    n_min = int(np.ceil(min_run_m / res))

    memo: dict[tuple[int, bytes], IntArray] = {}
    probe_memo: dict[tuple[int, int, int], tuple[IntArray, IntArray, IntArray, int]] = {}

    def cov(i: int, flags: BoolArray) -> IntArray:
        """Passes of drone i's ``flags`` per sprayable cell (the same flags are stamped once)."""
        on = flags & near[i]
        key = (i, np.packbits(on).tobytes())
        if key not in memo:
            memo[key], pid[0] = stamp_passes(grid, xy_m[i], on, radius_m, index=index, mark=mark, pid=pid[0],
                                             size=n_sp)
        return memo[key]

    def probes_of(i: int, d0: int, d1: int) -> tuple[IntArray, IntArray, IntArray, int]:
        if (i, d0, d1) not in probe_memo:
            probes, probe_of = _probes(xy_m[i, d0:d1], res)
            first, last = first_last_probe(grid, probes, radius_m, index=index, size=n_sp)
            probe_memo[i, d0, d1] = (probe_of, first, last, probes.shape[0])
        return probe_memo[i, d0, d1]

    def descend(flags: BoolArray) -> BoolArray:
        own = [cov(i, flags[i]) for i in range(n)]
        total = np.sum(own, axis=0)
        # A detour's best stretch depends only on the other valves and on this drone's valves
        # outside the detour: when no stretch was taken since it was last searched, the
        # search would find the same one again, so it is skipped (exactly the same plan).
        accepted = 0
        searched_at: dict[tuple[int, int], int] = {}
        detours = [runs(cand[i]) for i in range(n)]
        for _ in range(_DESCENT_ROUNDS):
            changed = False
            for i in range(n):
                for d0, d1 in detours[i]:
                    if searched_at.get((i, d0)) == accepted:
                        continue
                    searched_at[i, d0] = accepted
                    r0, r1 = _run_around(spray[i], d0, d1)
                    rest = flags[i].copy()
                    rest[r0:r1] = False
                    pre_sel = np.zeros_like(rest)
                    pre_sel[r0:d0] = flags[i, r0:d0]
                    post_sel = np.zeros_like(rest)
                    post_sel[d1:r1] = flags[i, d1:r1]
                    probe_of, first, last, m = probes_of(i, d0, d1)
                    a, b = best_gap_parts_kernel(total, own[i], cov(i, rest), cov(i, pre_sel), cov(i, post_sel),
                                                 first, last, m, n_min, 0 if d0 > r0 else n_min,
                                                 0 if r1 > d1 else n_min)
                    trial = flags[i].copy()
                    trial[d0:d1] = spray[i, d0:d1] & ~((probe_of >= a) & (probe_of < b))
                    if np.array_equal(trial, flags[i]):
                        continue
                    new = cov(i, trial)
                    if miscount_kernel(total, own[i], new) < miscount_kernel(total, own[i], own[i]):
                        flags[i], total, changed = trial, total - own[i] + new, True
                        own[i] = new
                        accepted += 1
                        searched_at[i, d0] = accepted
            if not changed:
                break
        return flags

    lane_cov = [cov(i, out[i] & ~cand[i]) > 0 for i in range(n)]
    rule = fraction_rule(grid, sprayable, xy_m, [_full(sprayable, c) for c in lane_cov], cand, spray=out,
                         radius_m=radius_m, min_new_fraction=min_new_fraction,
                         cov=lambda i, f: _full(sprayable, cov(i, f) > 0))
    return descend(rule)


def _full(sprayable: BoolArray, values: BoolArray) -> BoolArray:
    """A per-sprayable-cell vector back on the whole (flat) raster (False elsewhere)."""
    out = np.zeros(sprayable.shape, dtype=np.bool_)
    out[sprayable] = values
    return out


def _run_around(spray_row: BoolArray, d0: int, d1: int) -> tuple[int, int]:
    """The spray-on run of a drone that contains the samples ``d0 .. d1-1``."""
    off_before = np.flatnonzero(~spray_row[:d0])
    off_after = np.flatnonzero(~spray_row[d1:])
    r0 = int(off_before[-1]) + 1 if off_before.size else 0
    r1 = d1 + int(off_after[0]) if off_after.size else spray_row.shape[0]
    return r0, r1

"""Spray flags per drone, with section control of the detouring drones.

Base flag: the leader's phase is SPRAY and the drone's centre is over the field
(inside the boundary, outside no-spray zones). Section control, as a boom
sprayer's automatic section control: the swaths of all samples flown on a drone's
own lane are committed first; then, drone by drone, a detouring sample sprays only
when at least ``min_new_fraction`` of its disc's sprayable cells are not yet covered,
and what it sprays is committed before the next drone. So a detour around a water
tower that crosses three lanes does not spray again what a neighbour covers.
"""

from __future__ import annotations

import numpy as np
import shapely

from agri_common.coverage import DEFAULT_RESOLUTION_M, CoverageGrid, SprayTrack, coverage_counts, make_grid
from agri_common.field import Field
from agri_common.types import BoolArray, FloatArray

_DISC_STRIDE = 2  # sample every 2nd raster cell of the disc (0.2 m at a 0.1 m raster)


def base_spray(field: Field, xy_m: FloatArray, spray_phase: BoolArray) -> BoolArray:
    """(n, N) valve on: spray phase and centre over the field outside no-spray zones."""
    x, y = xy_m[..., 0], xy_m[..., 1]
    on = spray_phase & shapely.contains_xy(field.boundary.buffer(1e-6), x, y)
    for zone in field.no_spray_zones:
        on &= ~shapely.contains_xy(zone, x, y)
    return np.asarray(on, dtype=np.bool_)


def _disc_offsets(radius_m: float, res_m: float) -> tuple[FloatArray, FloatArray]:
    k = int(np.ceil(radius_m / res_m))
    di, dj = np.mgrid[-k:k + 1:_DISC_STRIDE, -k:k + 1:_DISC_STRIDE]
    keep = (di * res_m) ** 2 + (dj * res_m) ** 2 <= radius_m**2
    return di[keep].astype(np.int64), dj[keep].astype(np.int64)


def _runs_shorter_than(mask: BoolArray, arclength_m: FloatArray, length_m: float) -> BoolArray:
    """Samples of the True runs of ``mask`` whose path length is below ``length_m``."""
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    out = np.zeros_like(mask)
    for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
        if arclength_m[b - 1] - arclength_m[a] < length_m:
            out[a:b] = True
    return out


def clean_switching(on: BoolArray, candidates: BoolArray, arclength_m: FloatArray, min_run_m: float) -> BoolArray:
    """Valve flags without switching flicker: among ``candidates``, off-gaps and on-runs
    shorter than ``min_run_m`` of path are filled and dropped (in that order)."""
    out = on.copy()
    gaps = _runs_shorter_than(candidates & ~out, arclength_m, min_run_m)
    out |= gaps & candidates
    short = _runs_shorter_than(out & candidates, arclength_m, min_run_m)
    # Only drop runs that lie wholly inside the candidates (a run joined to a lane run stays).
    edges = np.diff(np.concatenate(([0], out.astype(np.int8), [0])))
    for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
        if np.all(short[a:b]) and np.all(candidates[a:b]):
            out[a:b] = False
    return out


def detour_windows(xy_m: FloatArray, detour: BoolArray, pad_m: float) -> list[tuple[float, float, float, float]]:
    """Bounding boxes (min_x, min_y, max_x, max_y) of the detour runs, padded, overlapping ones merged."""
    boxes: list[list[float]] = []
    for i in range(xy_m.shape[0]):
        edges = np.diff(np.concatenate(([0], detour[i].astype(np.int8), [0])))
        for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
            p = xy_m[i, a:b]
            boxes.append([*(p.min(axis=0) - pad_m), *(p.max(axis=0) + pad_m)])
    merged = True
    while merged:
        merged = False
        for u in range(len(boxes)):
            for v in range(u + 1, len(boxes)):
                A, B = boxes[u], boxes[v]
                if A[0] <= B[2] and B[0] <= A[2] and A[1] <= B[3] and B[1] <= A[3]:
                    boxes[u] = [min(A[0], B[0]), min(A[1], B[1]), max(A[2], B[2]), max(A[3], B[3])]
                    del boxes[v]
                    merged = True
                    break
            if merged:
                break
    return [(b[0], b[1], b[2], b[3]) for b in boxes]


def section_control(
    field: Field, xy_m: FloatArray, spray: BoolArray, detour: BoolArray, *, radius_m: float,
    min_new_fraction: float, resolution_m: float = DEFAULT_RESOLUTION_M, min_run_m: float = 1.0,
) -> BoolArray:
    """(n, N) valve flags after section control of the ``detour`` samples.

    Each window around the detours (merged where they overlap) is rastered with the
    coverage module's lattice and decided by :func:`section_control_window`.
    """
    out = spray.copy()
    for box in detour_windows(xy_m, detour & spray, 2.0 * radius_m + resolution_m):
        grid = make_grid(field, resolution_m, bounds_m=box)
        near = ((xy_m[..., 0] >= box[0] - radius_m) & (xy_m[..., 0] <= box[2] + radius_m)
                & (xy_m[..., 1] >= box[1] - radius_m) & (xy_m[..., 1] <= box[3] + radius_m))
        inside = ((xy_m[..., 0] >= box[0]) & (xy_m[..., 0] <= box[2])
                  & (xy_m[..., 1] >= box[1]) & (xy_m[..., 1] <= box[3]))
        local = section_control_window(grid, xy_m, spray & near, detour & inside, radius_m=radius_m,
                                       min_new_fraction=min_new_fraction, min_run_m=min_run_m)
        sel = detour & inside
        out[sel] = local[sel]
    return out


def section_control_window(
    grid: CoverageGrid, xy_m: FloatArray, spray: BoolArray, detour: BoolArray, *, radius_m: float,
    min_new_fraction: float, min_run_m: float = 1.0,
) -> BoolArray:
    """(n, N) valve flags after section control of the ``detour`` samples, on one raster.

    A detouring drone's disc is compared with what the *other* drones cover on their
    lanes and with the detours already decided (its own lane runs are one pass with
    the detour, so overlapping them is not spraying twice). Switching is cleaned of
    runs and gaps shorter than ``min_run_m``.
    """
    n = xy_m.shape[0]
    out = spray.copy()
    lane = spray & ~detour
    lane_cov = [coverage_counts(grid, [SprayTrack(i, xy_m[i], lane[i], radius_m)]) > 0 for i in range(n)]
    committed = np.zeros(grid.shape, dtype=np.bool_)
    sprayable = grid.in_field & ~grid.excluded
    di, dj = _disc_offsets(radius_m, grid.resolution_m)
    ny, nx = grid.shape
    for i in range(n):
        cand = np.flatnonzero(spray[i] & detour[i])
        if cand.size == 0:
            continue
        covered = committed.copy()
        for j in range(n):
            if j != i:
                covered |= lane_cov[j]
        ell = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(xy_m[i], axis=0), axis=1))))
        # Decide at samples about one raster cell of path apart; the others take the nearest decision.
        step = np.floor(ell[cand] / grid.resolution_m)
        keep = np.concatenate(([True], np.diff(step) > 0))
        probe = cand[keep]
        ci = np.floor((xy_m[i, probe, 1] - grid.y0_m) / grid.resolution_m).astype(np.int64)
        cj = np.floor((xy_m[i, probe, 0] - grid.x0_m) / grid.resolution_m).astype(np.int64)
        ii = np.clip(ci[:, None] + di[None, :], 0, ny - 1)
        jj = np.clip(cj[:, None] + dj[None, :], 0, nx - 1)
        sp = sprayable[ii, jj]
        new = sp & ~covered[ii, jj]
        n_sp = sp.sum(axis=1)
        frac = np.where(n_sp > 0, new.sum(axis=1) / np.maximum(n_sp, 1), 0.0)
        out[i, cand] = (frac >= min_new_fraction)[np.cumsum(keep) - 1]
        out[i] = clean_switching(out[i], spray[i] & detour[i], ell, min_run_m) & spray[i]
        mine = out[i] & detour[i]
        committed |= coverage_counts(grid, [SprayTrack(i, xy_m[i], mine, radius_m)]) > 0
    return out

"""Per-drone deformation on the cross line: detour only the drones whose lane meets a keep-out.

For every keep-out and every run of samples in which it cuts some drone's lane, a
side is chosen per blocked drone (at the run's widest chord, over the monotone
splits "lower ones pass below, upper ones above", minimising the lateral moves with
a weight (``clear_lane_weight``) on moving a drone whose lane is clear, and rejecting splits that
leave the field or touch another keep-out). Each blocked drone then needs
``s_i >= c + h`` (above) or ``s_i <= c - h`` (below) while the chord cuts its lane.

The requirements are met by smooth envelopes (:func:`agri_formation.lateral.envelope`)
in the leader's arc length, so a detour's shape does not depend on the time law.
Spacing is enforced by two sweeps: upwards (a drone pushed up pushes the next one
to ``s_i + d``) and downwards. Drones whose lanes are clear keep ``s_i = o_i``
exactly unless a neighbour's detour would come within the minimum separation.
"""

from __future__ import annotations

import numpy as np
from shapely.geometry import Polygon

from agri_common.field import Field
from agri_common.types import BoolArray, FloatArray, IntArray
from agri_formation.bounds_kernels import active_kernel, bounds_kernel, chord_runs_kernel, widest_kernel
from agri_formation.config import FormationConfig
from agri_formation.kernels import sweeps_kernel
from agri_formation.lateral import bump_half_width, field_limits, runs

_INSIDE_TOL_M = 1e-9


def keepout_discs(field: Field, buffer_m: float) -> tuple[FloatArray, FloatArray]:
    """(K, 2) centres and (K,) keep-out radii R0 + margin + buffer (m)."""
    if not field.obstacles:
        return np.zeros((0, 2)), np.zeros(0)
    centers = np.array([ob.center_m for ob in field.obstacles], dtype=np.float64)
    radii = np.array([field.keepout_radius_m(ob) + buffer_m for ob in field.obstacles])
    return centers, radii


def solve_line(offsets: FloatArray, lower: FloatArray, upper: FloatArray, spacing_min_m: float) -> FloatArray:
    """Positions on one cross line: each >= lower, <= upper, neighbours >= spacing apart.

    Upward and downward sweeps from the nominal offsets (sorted ascending).
    """
    n = offsets.shape[0]
    up = offsets.copy()
    down = offsets.copy()
    for i in range(n):
        up[i] = max(offsets[i], lower[i], up[i - 1] + spacing_min_m if i else -np.inf)
    for i in range(n - 1, -1, -1):
        down[i] = min(offsets[i], upper[i], down[i + 1] - spacing_min_m if i < n - 1 else np.inf)
    return up + down - offsets


def lateral_bounds(
    origin_m: FloatArray, axis: FloatArray, offsets: FloatArray, field: Field, *,
    regions: tuple[Polygon, Polygon], spraying: BoolArray, cfg: FormationConfig, widen_m: float = 0.0,
) -> tuple[FloatArray, FloatArray, IntArray]:
    """Per drone and sample, the keep-out lower and upper bounds on ``s`` (n, N), and the
    runs of samples where some bound is set, as rows (keep-out, start, stop), half-open
    (everywhere else the bounds are -inf/inf).

    ``regions`` is (field plus margin while spraying, field plus turn margin); the
    region of a sample follows ``spraying``. Each bound is ``widen_m`` beyond its chord (the
    blocked lanes are those inside the chord itself).
    """
    n, N = offsets.shape[0], origin_m.shape[0]
    lower = np.full((n, N), -np.inf)
    upper = np.full((n, N), np.inf)
    centers, radii = keepout_discs(field, cfg.tracking_buffer_m)
    if radii.size == 0:
        return lower, upper, np.zeros((0, 3), dtype=np.int64)
    a, b = np.empty((N, radii.size)), np.empty((N, radii.size))
    h, w = np.empty_like(a), np.empty_like(a)
    off = np.ascontiguousarray(offsets, dtype=np.float64)
    found = chord_runs_kernel(np.ascontiguousarray(origin_m), np.ascontiguousarray(axis), centers, radii, off,
                              _INSIDE_TOL_M, a, b, h, w)  # a, b, h, w set on the runs' lines only
    ks = widest_kernel(found, w)
    lo_f, hi_f = np.empty(ks.shape[0]), np.empty(ks.shape[0])
    for r, sel in ((0, spraying[ks]), (1, ~spraying[ks])):
        if np.any(sel):
            lo_f[sel], hi_f[sel] = field_limits(origin_m[ks[sel]], axis[ks[sel]], regions[r])
    bounds_kernel(found, a, b, h, off, ks, lo_f, hi_f, _INSIDE_TOL_M, cfg.min_separation_m, cfg.clear_lane_weight,
                  widen_m, lower, upper)
    return lower, upper, found


def deform_lateral(
    origin_m: FloatArray, axis: FloatArray, arclength_m: FloatArray, offsets: FloatArray, *,
    field: Field, regions: tuple[Polygon, Polygon], spraying: BoolArray, cfg: FormationConfig,
    widen_m: float = 0.0,
) -> FloatArray:
    """(n, N) lateral coordinates of every drone on every cross line (m); the keep-outs' bounds
    and the spacing ``widen_m`` wider."""
    lower, upper, touched = lateral_bounds(origin_m, axis, offsets, field, regions=regions, spraying=spraying,
                                           cfg=cfg, widen_m=widen_m)
    result: FloatArray = np.repeat(offsets[:, None], origin_m.shape[0], axis=1)
    # Only the stretches with a bound, grown by the widest bump any requirement there can
    # make, change: elsewhere every requirement is zero (the lanes are >= min_separation_m
    # apart) and no bump reaches.
    active = np.zeros(origin_m.shape[0], dtype=np.bool_)
    r_max = active_kernel(touched, lower, upper, np.ascontiguousarray(offsets, dtype=np.float64), active)
    if r_max <= 0.0:
        return result
    reach = float(bump_half_width(np.array([r_max]), cfg.detour_slope, cfg.detour_min_width_m,
                                  cfg.detour_max_curvature_per_m)[0]) + 1e-6
    off = np.ascontiguousarray(offsets, dtype=np.float64)
    for a, b in _grown_runs(active, arclength_m, reach):
        out = np.empty((offsets.shape[0], b - a))
        sweeps_kernel(np.ascontiguousarray(lower[:, a:b]), np.ascontiguousarray(upper[:, a:b]),
                      np.ascontiguousarray(arclength_m[a:b]), off, cfg.min_separation_m + widen_m, cfg.detour_slope,
                      cfg.detour_min_width_m, cfg.detour_max_curvature_per_m, out)
        result[:, a:b] = out
    return result


def _grown_runs(mask: BoolArray, coord: FloatArray, reach: float) -> list[tuple[int, int]]:
    """The runs of ``mask`` grown by ``reach`` of ``coord`` on both sides, overlapping ones merged."""
    out: list[tuple[int, int]] = []
    for a, b in runs(mask):
        lo = int(np.searchsorted(coord, coord[a] - reach, side="left"))
        hi = int(np.searchsorted(coord, coord[b - 1] + reach, side="right"))
        if out and lo <= out[-1][1]:
            out[-1] = (out[-1][0], max(hi, out[-1][1]))
        else:
            out.append((lo, hi))
    return out

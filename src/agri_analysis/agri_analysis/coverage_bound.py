"""A lower bound on planned over- and under-spray round the keep-outs: what the geometry allows.

The question: can any plan reach a coverage target, #4's 0.05 % each, on a given field?

Two rules of the formation contract (#4) decide it:

- a drone whose lane line is clear of every keep-out (R0 + margin) *keeps its lane exactly*,
  and sprays its swath;
- every drone's centre stays outside every keep-out.

The spray model is :mod:`agri_common.coverage`'s: a disc of radius ``r`` on the 0.1 m raster,
where a cell that two passes cover is over-sprayed.

Definitions:

- **B** is the ground of the clear lanes' swaths: the sprayable cells within ``r`` of a clear lane's line.
- **Allowed centre:** a point outside every keep-out.
- **Clean centre:** an allowed centre whose disc reaches no cell of B.
- **Hard cell:** a sprayable cell outside B that is within ``r`` of no clean centre.

A plan that sprays a hard cell ``p`` does so with a disc that also covers cells of B. The clear
lane's pass covers those cells too, so the plan over-sprays at least
``cost(p) = min |D(q, r) & B|`` over the allowed centres ``q`` within ``r`` of ``p``.
A hard cell left unsprayed is under-spray.

Hard regions more than ``4 r`` apart share no cell of B: a disc that covers ``p`` covers cells
of B within ``2 r`` of ``p``. So, for a plan whose under-spray is at most ``U``, left as
``u_j`` cells in region ``j``:

- it sprays at least ``|S_j| - u_j`` of region ``j``'s cells;
- hence it sprays one costing at least ``c_j(u_j)``, the ``(|S_j| - u_j)``-th cheapest;
- hence its over-spray is at least the sum over ``j`` of ``c_j(u_j)``.

Minimising that sum over the splits of ``U`` gives :attr:`CoverageBound.over_min_m2`, a
curve against ``U``. It is a lower bound, not an estimate. The minimisation runs over budgets in
steps of :data:`BUDGET_STEP_CELLS`; each region's share rounded up to a step costs at most one
step per region, so the curve at ``U`` is read at ``U`` plus one step per region.

Discretisation never makes it stronger:

- the centres are the raster's cell centres, with the keep-outs shrunk by half a cell diagonal;
- the discs reach ``r`` plus that half diagonal;
- the cost counts only the cells of B within ``r`` minus it.

The field's own limit on the drones is left out, which only weakens the bound. No time enters
it: it holds whatever the separation rule and the time law.

The core imports no rclpy; :mod:`agri_analysis.bench_coverage_bound` is the command line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage, signal
from shapely.geometry import LineString, Point

from agri_analysis.errors import BoundError
from agri_common.coverage import DEFAULT_RESOLUTION_M, DEFAULT_SPRAY_RADIUS_M, CoverageGrid, make_grid, pass_mask
from agri_common.field import Field
from agri_common.types import BoolArray, FloatArray, IntArray

DEFAULT_N_DRONES = 5
BUDGET_STEP_CELLS = 5
"""The under-spray budgets of the curve are multiples of this many cells (0.05 m^2 at 0.1 m)."""


@dataclass(frozen=True)
class Lane:
    """One drone's lane of one pass: the segment its centre flies, ENU (m)."""

    start_m: tuple[float, float]
    end_m: tuple[float, float]
    clear: bool


@dataclass(frozen=True)
class HardRegion:
    """Hard cells that one group of discs can reach (regions further apart share no cell of B).

    Attributes:
        nearest_obstacle: name of the obstacle closest to the region's cells.
        area_m2: the region's hard ground (m^2).
        costs_m2: every hard cell's cost, ascending (m^2 of B a disc covering it must spray).
        centroid_m: the cells' mean position (m).
    """

    nearest_obstacle: str
    area_m2: float
    costs_m2: FloatArray
    centroid_m: tuple[float, float]


@dataclass(frozen=True)
class CoverageBound:
    """The bound for one field and formation.

    Attributes:
        field_area_m2: the whole field's area (the percentages' base).
        lanes: every lane of every pass.
        regions: the hard regions.
        hard: (ny, nx) hard cells on ``grid``.
        hard_cost_m2: (ny, nx) each hard cell's cost (m^2), NaN elsewhere.
        grid: the coverage raster (the report's lattice).
        under_budget_m2: (K,) under-spray budgets, 0 up to all hard ground (m^2).
        over_min_m2: (K,) the least over-spray any plan with at most that under-spray has (m^2).
    """

    field_area_m2: float
    lanes: tuple[Lane, ...]
    regions: tuple[HardRegion, ...]
    hard: BoolArray
    hard_cost_m2: FloatArray
    grid: CoverageGrid
    under_budget_m2: FloatArray
    over_min_m2: FloatArray

    @property
    def hard_area_m2(self) -> float:
        """All hard ground (m^2)."""
        return float(sum(r.area_m2 for r in self.regions))

    def over_min_at(self, under_m2: float) -> float:
        """The least over-spray (m^2) of a plan whose under-spray is at most ``under_m2``
        (the curve at the first budget at or above it)."""
        i = int(np.searchsorted(self.under_budget_m2, under_m2 - 1e-9, side="left"))
        return float(self.over_min_m2[min(i, self.over_min_m2.size - 1)])

    def under_min_at(self, over_m2: float) -> float:
        """The least under-spray (m^2) of a plan whose over-spray is at most ``over_m2``: more
        than the largest budget whose bound exceeds ``over_m2``, so at least one cell more."""
        above = np.flatnonzero(self.over_min_m2 > over_m2 + 1e-9)
        if not above.size:
            return 0.0
        return float(self.under_budget_m2[above[-1]]) + self.grid.cell_area_m2


def formation_lanes(field: Field, n_drones: int = DEFAULT_N_DRONES, spray_radius_m: float = DEFAULT_SPRAY_RADIUS_M,
                    pass_angle_rad: float | None = None) -> tuple[Lane, ...]:
    """Every drone's lane: the planner's passes (:mod:`agri_planner.route`) with the formation's
    lateral offsets, multiples of the spray diameter centred on the pass. A lane is clear when its
    segment keeps at least R0 + margin from every obstacle's centre."""
    from agri_planner.route import auto_pass_angle, pass_strips

    if isinstance(n_drones, bool) or not isinstance(n_drones, int) or n_drones < 1:
        raise BoundError(f"{field.source}: n_drones must be an integer >= 1, got {n_drones!r}")
    if not (math.isfinite(spray_radius_m) and spray_radius_m > 0):
        raise BoundError(f"{field.source}: spray_radius_m must be > 0, got {spray_radius_m!r}")
    from agri_formation.config import lateral_offsets_m

    d = 2.0 * spray_radius_m
    angle = auto_pass_angle(field, n_drones * d) if pass_angle_rad is None else pass_angle_rad
    ca, sa = math.cos(angle), math.sin(angle)
    lanes = []
    for c, s0, s1 in pass_strips(field.boundary, angle, n_drones * d):
        for offset in lateral_offsets_m(n_drones, d):
            o = c + offset
            a = (s0 * ca - o * sa, s0 * sa + o * ca)
            b = (s1 * ca - o * sa, s1 * sa + o * ca)
            line = LineString([a, b])
            lanes.append(Lane(a, b, all(line.distance(Point(ob.center_m)) >= field.keepout_radius_m(ob)
                                        for ob in field.obstacles)))
    return tuple(lanes)


def _disc(radius_cells: float) -> BoolArray:
    k = math.floor(radius_cells)
    u = np.arange(-k, k + 1, dtype=np.float64)
    return (u[None, :] ** 2 + u[:, None] ** 2) <= radius_cells**2


def _disc_count(mask: BoolArray, radius_cells: float) -> FloatArray:
    """For every cell, how many ``mask`` cells lie within ``radius_cells`` of it (FFT, rounded)."""
    out = signal.fftconvolve(mask.astype(np.float64), _disc(radius_cells).astype(np.float64), mode="same")
    return np.asarray(np.rint(out), dtype=np.float64)


def _min_over_disc(values: FloatArray, cells: IntArray, radius_cells: float) -> FloatArray:
    """For each (row, col) in ``cells``, the minimum of ``values`` within ``radius_cells`` of it
    (cells beyond the raster count as +inf)."""
    k = math.floor(radius_cells)
    di, dj = np.nonzero(_disc(radius_cells))
    di, dj = di - k, dj - k
    ny, nx = values.shape
    out = np.full(cells.shape[0], np.inf)
    for lo in range(0, cells.shape[0], 256):
        ii = cells[lo:lo + 256, 0, None] + di[None, :]
        jj = cells[lo:lo + 256, 1, None] + dj[None, :]
        ok = (ii >= 0) & (ii < ny) & (jj >= 0) & (jj < nx)
        v = np.where(ok, values[np.clip(ii, 0, ny - 1), np.clip(jj, 0, nx - 1)], np.inf)
        out[lo:lo + 256] = v.min(axis=1)
    return out


def _region_curves(regions: list[FloatArray], max_cells: int, step: int) -> FloatArray:
    """Min-plus combination of the regions' cost curves: (max_cells // step + 1,) least summed cost
    (cells) with at most ``b * step`` cells left unsprayed in all."""
    nb = max_cells // step + 1
    total = np.zeros(nb)
    for costs in regions:
        n = costs.size
        u = np.arange(nb) * step  # cells of this region left unsprayed
        f = np.where(u < n, costs[np.clip(n - u - 1, 0, n - 1)], 0.0)
        # total'[b] = min over a <= b of total[b - a] + f[a]
        idx = np.arange(nb)[:, None] - np.arange(nb)[None, :]
        cand = np.where(idx >= 0, total[np.clip(idx, 0, nb - 1)] + f[None, :], np.inf)
        total = cand.min(axis=1)
    return total


def coverage_bound(field: Field, n_drones: int = DEFAULT_N_DRONES,
                   spray_radius_m: float = DEFAULT_SPRAY_RADIUS_M,
                   resolution_m: float = DEFAULT_RESOLUTION_M,
                   pass_angle_rad: float | None = None) -> CoverageBound:
    """The bound for ``field`` flown by ``n_drones`` abreast (see the module docstring).

    Raises:
        BoundError: bad formation parameters.
    """
    if not (math.isfinite(resolution_m) and 0 < resolution_m <= spray_radius_m / 5):
        raise BoundError(f"{field.source}: resolution_m must be in (0, spray_radius_m / 5], got {resolution_m!r}")
    lanes = formation_lanes(field, n_drones, spray_radius_m, pass_angle_rad)
    grid = make_grid(field, resolution_m, pad_m=spray_radius_m + resolution_m)
    h = resolution_m
    slack = h * math.sqrt(2.0) / 2.0
    xs, ys = grid.centers()
    gx, gy = np.meshgrid(xs, ys)
    sprayable = grid.in_field & ~grid.excluded
    b_cells = np.zeros(grid.shape, dtype=np.bool_)
    for ln in lanes:
        if ln.clear:
            b_cells |= pass_mask(grid, np.array([ln.start_m, ln.end_m]), spray_radius_m)
    b_cells &= sprayable
    allowed = np.ones(grid.shape, dtype=np.bool_)
    nearest = np.full(grid.shape, -1, dtype=np.int64)
    best = np.full(grid.shape, np.inf)
    for i, ob in enumerate(field.obstacles):
        d = np.hypot(gx - ob.center_m[0], gy - ob.center_m[1])
        allowed &= d >= field.keepout_radius_m(ob) - slack
        nearer = d - ob.radius_m < best
        nearest[nearer], best[nearer] = i, (d - ob.radius_m)[nearer]
    r_in, r_out = (spray_radius_m - slack) / h, (spray_radius_m + slack) / h
    b_inner = _disc_count(b_cells, r_in)  # cells of B a centre's disc surely covers
    clean = allowed & (b_inner == 0)
    reach = _disc_count(clean, r_out) > 0
    hard = sprayable & ~b_cells & ~reach
    cells = np.argwhere(hard)
    cost = _min_over_disc(np.where(allowed, b_inner, np.inf), cells, r_out) * grid.cell_area_m2
    labels, n_regions = ndimage.label(_disc_count(hard, 2.0 * spray_radius_m / h) > 0)
    region_of = labels[hard]
    regions: list[HardRegion] = []
    for j in range(1, n_regions + 1):
        sel = region_of == j
        if not np.any(sel):
            continue
        near = np.bincount(nearest[cells[sel, 0], cells[sel, 1]].clip(0), minlength=max(1, len(field.obstacles)))
        name = field.obstacles[int(np.argmax(near))].name if field.obstacles else "-"
        regions.append(HardRegion(name, float(sel.sum()) * grid.cell_area_m2, np.sort(cost[sel]),
                                  (float(gx[hard][sel].mean()), float(gy[hard][sel].mean()))))
    n_hard = int(cells.shape[0])
    step, n_reg = BUDGET_STEP_CELLS, len(regions)
    dp = _region_curves([r.costs_m2 / grid.cell_area_m2 for r in regions], n_hard + step * (n_reg + 1), step)
    # a share u_j costs at least its region's curve at ceil(u_j / step) steps, and those add up
    # to at most one step per region more than the budget
    curve_cells = dp[np.minimum(np.arange(dp.size) + n_reg, dp.size - 1)]
    budgets = np.arange(curve_cells.size, dtype=np.float64) * (step * grid.cell_area_m2)
    cost_map = np.full(grid.shape, np.nan)
    cost_map[hard] = cost
    return CoverageBound(grid.field_area_m2, lanes, tuple(regions), hard, cost_map, grid, budgets,
                         curve_cells * grid.cell_area_m2)

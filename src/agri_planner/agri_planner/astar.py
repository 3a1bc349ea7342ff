"""A* grid baseline (stands in for the paper's comparison, Li et al.).

An honest baseline: a square grid of ``cell_m`` (0.5 m) over the field plus the turn
margin, 8-connected (step costs 1 and sqrt 2 cells), a binary heap (:mod:`heapq`), and
the admissible Euclidean heuristic. A cell is blocked when its centre lies outside the
field plus margin, or within a keep-out grown by half a cell diagonal, so a straight
move between two free cell centres never cuts into the keep-out itself.

The path runs from the exact start through cell centres to the exact goal. Start or
goal cells that are blocked are replaced by the nearest free cell within two cells.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import Polygon

from agri_common.types import BoolArray, FloatArray
from agri_planner.errors import PlannerConfigError, PlannerError

SQRT2 = math.sqrt(2.0)
_NEIGHBOURS = ((1, 0, 1.0), (-1, 0, 1.0), (0, 1, 1.0), (0, -1, 1.0),
               (1, 1, SQRT2), (1, -1, SQRT2), (-1, 1, SQRT2), (-1, -1, SQRT2))


@dataclass(frozen=True)
class Grid:
    """Occupancy grid: ``free[iy, ix]`` for the cell centred at ``origin + (ix, iy) * cell``."""

    origin_xy_m: tuple[float, float]
    cell_m: float
    free: BoolArray
    free_flat: list[bool] = field(default_factory=list, repr=False, compare=False)
    """Row-major ``free`` as a Python list (fast element access in the search)."""

    def __post_init__(self) -> None:
        if not self.free_flat:
            object.__setattr__(self, "free_flat", self.free.ravel().tolist())

    @property
    def shape(self) -> tuple[int, int]:
        """(ny, nx)."""
        return (int(self.free.shape[0]), int(self.free.shape[1]))

    def centre(self, ix: int, iy: int) -> tuple[float, float]:
        """Centre of cell (ix, iy) (m)."""
        return (self.origin_xy_m[0] + ix * self.cell_m, self.origin_xy_m[1] + iy * self.cell_m)

    def cell_of(self, xy: FloatArray) -> tuple[int, int]:
        """Nearest cell (ix, iy) of a point, clamped to the grid."""
        ny, nx = self.shape
        ix = round((float(xy[0]) - self.origin_xy_m[0]) / self.cell_m)
        iy = round((float(xy[1]) - self.origin_xy_m[1]) / self.cell_m)
        return (min(max(ix, 0), nx - 1), min(max(iy, 0), ny - 1))


def build_grid(region: Polygon, obstacles_xy_r: FloatArray, cell_m: float = 0.5) -> Grid:
    """Rasterise the free space: inside ``region`` and outside the keep-out discs (K, 3)."""
    if not (math.isfinite(cell_m) and cell_m > 0):
        raise PlannerConfigError(f"A* cell_m must be finite and > 0, got {cell_m!r}")
    x0, y0, x1, y1 = region.bounds
    nx = math.floor((x1 - x0) / cell_m) + 1
    ny = math.floor((y1 - y0) / cell_m) + 1
    xs = x0 + cell_m * np.arange(nx)
    ys = y0 + cell_m * np.arange(ny)
    gx, gy = np.meshgrid(xs, ys)
    free = np.asarray(shapely.contains_xy(region, gx, gy), dtype=bool)
    grow = 0.5 * SQRT2 * cell_m
    for cx, cy, r in np.asarray(obstacles_xy_r, dtype=np.float64).reshape(-1, 3):
        free &= (gx - cx) ** 2 + (gy - cy) ** 2 > (r + grow) ** 2
    return Grid((float(x0), float(y0)), float(cell_m), free)


def _free_cell_near(grid: Grid, xy: FloatArray, what: str) -> tuple[int, int]:
    ix, iy = grid.cell_of(xy)
    ny, nx = grid.shape
    if grid.free[iy, ix]:
        return ix, iy
    best: tuple[float, int, int] | None = None
    for dy in range(-2, 3):
        for dx in range(-2, 3):
            jx, jy = ix + dx, iy + dy
            if 0 <= jx < nx and 0 <= jy < ny and grid.free[jy, jx]:
                cx, cy = grid.centre(jx, jy)
                d = math.hypot(cx - float(xy[0]), cy - float(xy[1]))
                if best is None or d < best[0]:
                    best = (d, jx, jy)
    if best is None:
        raise PlannerError(f"A*: the {what} ({float(xy[0]):.2f}, {float(xy[1]):.2f}) has no free cell nearby")
    return best[1], best[2]


def plan_astar(start_xy_m: object, goal_xy_m: object, grid: Grid) -> FloatArray:
    """Shortest 8-connected grid path from start to goal, as an (M, 2) polyline (m).

    Raises:
        PlannerError: no free cell near the start or goal, or the goal is unreachable.
    """
    start = np.asarray(start_xy_m, dtype=np.float64).reshape(2)
    goal = np.asarray(goal_xy_m, dtype=np.float64).reshape(2)
    sx, sy = _free_cell_near(grid, start, "start")
    tx, ty = _free_cell_near(grid, goal, "goal")
    ny, nx = grid.shape
    free = grid.free_flat
    s_idx, t_idx = sy * nx + sx, ty * nx + tx
    g: dict[int, float] = {s_idx: 0.0}
    parent: dict[int, int] = {s_idx: -1}
    closed: set[int] = set()
    heap: list[tuple[float, float, int]] = [(math.hypot(tx - sx, ty - sy), 0.0, s_idx)]
    while heap:
        _, g_cur, cur = heapq.heappop(heap)
        if cur in closed:
            continue
        if cur == t_idx:
            break
        closed.add(cur)
        cy, cx = divmod(cur, nx)
        for dx, dy, cost in _NEIGHBOURS:
            jx, jy = cx + dx, cy + dy
            if jx < 0 or jy < 0 or jx >= nx or jy >= ny:
                continue
            j = jy * nx + jx
            if not free[j] or j in closed:
                continue
            g_new = g_cur + cost
            if g_new < g.get(j, math.inf):
                g[j] = g_new
                parent[j] = cur
                heapq.heappush(heap, (g_new + math.hypot(tx - jx, ty - jy), g_new, j))
    else:
        raise PlannerError(
            f"A*: target ({float(goal[0]):.2f}, {float(goal[1]):.2f}) is unreachable from "
            f"({float(start[0]):.2f}, {float(start[1]):.2f})"
        )
    cells = []
    k = t_idx
    while k != -1:
        cells.append(k)
        k = parent[k]
    cells.reverse()
    iy_arr, ix_arr = np.divmod(np.asarray(cells), nx)
    centres = np.column_stack(
        [grid.origin_xy_m[0] + ix_arr * grid.cell_m, grid.origin_xy_m[1] + iy_arr * grid.cell_m]
    )
    path = np.vstack([start, centres, goal])
    keep = np.concatenate([[True], np.hypot(*np.diff(path, axis=0).T) > 1e-12])
    return np.asarray(path[keep], dtype=np.float64)

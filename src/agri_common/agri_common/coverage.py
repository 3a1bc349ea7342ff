"""Spray coverage raster: one module serves planning (planned coverage of the
formation's trajectories) and reporting (coverage flown in a recorded bag).

Spray model:

- While its valve is on, a drone sprays a disc of radius ``radius_m`` (3 m by
  default) around its ground projection (the z coordinate is ignored).
- The ground is rasterised in square cells of ``resolution_m`` (0.1 m); a cell
  is covered by a footprint when its centre is inside it.
- A *pass* is one contiguous run of samples with the valve on. The footprint of a
  pass is the union of the discs along it: the union of the capsules around each
  segment between consecutive samples, which is exact for straight-line motion
  between samples.
- A valve that reopens less than one spray radius from where it closed, not
  behind it, the drone heading on the way it was, continues the same pass: a drone that stopped there
  (a fleet hold, a rewind) or shut its valve for a moment and goes on doses no
  ground twice, so the two runs are not two passes that overlap by a lens. The
  pass's footprint is the union of its runs' (the ground between them stays
  unsprayed where no disc reached it). One that comes back the other way starts
  a new pass.
- Each cell counts the number of distinct passes (of any drone) that covered it:
  0 is under-sprayed, 1 is right, 2 or more is over-sprayed (two drones, or the
  same drone in two separate passes).
- Only cells inside the field boundary count. Cells over obstacles (within R0)
  and inside no-spray zones are *excluded*: they are neither under- nor
  over-sprayed. Percentages are of the whole field area (the paper's convention).
- Cells outside the field that were sprayed are reported as ``outside_m2``.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import numpy as np
from shapely.geometry import LineString, Polygon

from agri_common.errors import CoverageError
from agri_common.field import Field
from agri_common.types import BoolArray, FloatArray, IntArray

DEFAULT_RESOLUTION_M = 0.1
DEFAULT_SPRAY_RADIUS_M = 3.0
HEADING_BASE_M = 0.5
REOPEN_BEHIND_TOLERANCE_M = DEFAULT_RESOLUTION_M
"""A run that reopens more than this (m) behind where the last closed, along its heading, re-sprays."""
"""Length (m) of track over which a run's heading at its end or start is taken."""
_SIMPLIFY_TOLERANCE_M = 0.002


@dataclass(frozen=True)
class SprayTrack:
    """Ground track of one drone with its valve state, per sample.

    ``xy_m`` is (N, 2) or (N, 3) ENU positions (m); ``spray`` is (N,) valve state.
    """

    drone_id: int
    xy_m: FloatArray
    spray: BoolArray
    radius_m: float = DEFAULT_SPRAY_RADIUS_M

    @property
    def resume_within_m(self) -> float:
        """A valve that reopens closer than this (m) to where it closed may continue the pass: the radius."""
        return self.radius_m

    def __post_init__(self) -> None:
        xy = np.asarray(self.xy_m, dtype=np.float64)
        if xy.ndim != 2 or xy.shape[1] not in (2, 3):
            raise CoverageError(f"track {self.drone_id}: xy_m must be (N, 2) or (N, 3), got {xy.shape}")
        spray = np.asarray(self.spray, dtype=np.bool_).reshape(-1)
        if spray.shape[0] != xy.shape[0]:
            raise CoverageError(f"track {self.drone_id}: spray has {spray.shape[0]} samples, xy {xy.shape[0]}")
        if not np.all(np.isfinite(xy)):
            raise CoverageError(f"track {self.drone_id}: positions contain NaN or inf")
        if not self.radius_m > 0:
            raise CoverageError(f"track {self.drone_id}: radius_m must be > 0")
        object.__setattr__(self, "xy_m", np.ascontiguousarray(xy[:, :2]))
        object.__setattr__(self, "spray", spray)

    def runs(self) -> Iterator[tuple[int, int]]:
        """(start, stop) sample indices of each contiguous valve-on run."""
        on = self.spray.astype(np.int8)
        edges = np.diff(np.concatenate(([0], on, [0])))
        yield from zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist(), strict=True)

    def passes(self) -> Iterator[tuple[FloatArray, ...]]:
        """Each pass as the (M, 2) polylines of its runs: a run, and the runs after it that
        each continue the one before (:meth:`continues`)."""
        group: list[FloatArray] = []
        prev: tuple[int, int] | None = None
        for a, b in self.runs():
            if prev is not None and not self.continues(*prev, a, b):
                yield tuple(group)
                group = []
            group.append(self.xy_m[a:b])
            prev = (a, b)
        if group:
            yield tuple(group)

    def continues(self, a0: int, b0: int, a1: int, b1: int) -> bool:
        """Whether valve-on run ``[a1, b1)`` continues run ``[a0, b0)``: the valve reopened less
        than ``resume_within_m`` from where it closed, not behind it, heading on the same way.
        A run's heading is its own motion over ``HEADING_BASE_M`` at that end; a run that
        moved less (a flicker of the valve, a standstill) has none and constrains nothing.
        A continuing run doses no ground twice: a point between the two was under the
        closing disc, then the reopening one, each for part of what one pass gives it."""
        closed, opened = self.xy_m[b0 - 1], self.xy_m[a1]
        if float(np.linalg.norm(opened - closed)) >= self.resume_within_m:
            return False
        back = np.flatnonzero(np.linalg.norm(self.xy_m[a0:b0] - closed, axis=1) >= HEADING_BASE_M)
        ahead = np.flatnonzero(np.linalg.norm(self.xy_m[a1:b1] - opened, axis=1) >= HEADING_BASE_M)
        h_close = closed - self.xy_m[a0 + int(back[-1])] if back.size else None
        h_open = self.xy_m[a1 + int(ahead[0])] - opened if ahead.size else None
        if h_close is not None:
            # reopened behind where it closed: the ground between is under both runs' discs again
            if float((opened - closed) @ h_close) / float(np.linalg.norm(h_close)) < -REOPEN_BEHIND_TOLERANCE_M:
                return False
            if h_open is not None and float(h_close @ h_open) <= 0.0:
                return False  # it came back the other way
        return True


@dataclass(frozen=True)
class CoverageGrid:
    """A raster over the field's bounding box, padded by ``pad_m``.

    Cell (row i, column j) has its centre at
    ``(x0 + (j + 0.5) * res, y0 + (i + 0.5) * res)``.
    """

    x0_m: float
    y0_m: float
    resolution_m: float
    shape: tuple[int, int]
    in_field: BoolArray
    excluded: BoolArray
    field_area_m2: float

    @property
    def cell_area_m2(self) -> float:
        """Area of one cell (m^2)."""
        return self.resolution_m * self.resolution_m

    def centers(self) -> tuple[FloatArray, FloatArray]:
        """Cell-centre coordinates along x (columns) and y (rows) (m)."""
        ny, nx = self.shape
        xs = self.x0_m + (np.arange(nx) + 0.5) * self.resolution_m
        ys = self.y0_m + (np.arange(ny) + 0.5) * self.resolution_m
        return xs.astype(np.float64), ys.astype(np.float64)


def polygon_mask(poly: Polygon, xs: FloatArray, ys: FloatArray) -> BoolArray:
    """(len(ys), len(xs)) cells whose centre is inside ``poly`` (even-odd rule over its rings).

    A scanline fill: per row, the x where each ring edge crosses the row's centre line,
    then the parity of crossings left of each cell centre. Equal to
    ``shapely.contains_xy`` except for centres exactly on an edge.
    """
    mask = np.zeros((ys.size, xs.size), dtype=np.bool_)
    for ring in (poly.exterior, *poly.interiors):
        c = np.asarray(ring.coords, dtype=np.float64)
        x0, y0, x1, y1 = c[:-1, 0], c[:-1, 1], c[1:, 0], c[1:, 1]
        yy = ys[:, None]
        crosses = ((y0 <= yy) & (yy < y1)) | ((y1 <= yy) & (yy < y0))
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = np.where(crosses, x0 + (yy - y0) * (x1 - x0) / (y1 - y0), np.inf)
        xc.sort(axis=1)
        for i in np.flatnonzero(crosses.any(axis=1)):
            row = xc[i][np.isfinite(xc[i])]
            mask[i] ^= (np.searchsorted(row, xs, side="right") % 2).astype(np.bool_)
    return mask


def grid_axes(
    field: Field, resolution_m: float = DEFAULT_RESOLUTION_M, pad_m: float = 10.0,
    bounds_m: tuple[float, float, float, float] | None = None,
) -> tuple[float, float, FloatArray, FloatArray]:
    """Lower-left corner (x0, y0) and cell-centre coordinates (xs, ys) of the raster of
    :func:`make_grid`: the field's bounds padded by ``pad_m``, or the window ``bounds_m`` of that
    same lattice."""
    if not (np.isfinite(resolution_m) and resolution_m > 0):
        raise CoverageError(f"resolution_m must be > 0, got {resolution_m}")
    minx, miny, maxx, maxy = field.bounds_m
    x0, y0 = minx - pad_m, miny - pad_m
    nx = int(np.ceil((maxx - minx + 2 * pad_m) / resolution_m))
    ny = int(np.ceil((maxy - miny + 2 * pad_m) / resolution_m))
    if bounds_m is not None:
        bx0, by0, bx1, by1 = (float(v) for v in bounds_m)
        if not (np.all(np.isfinite([bx0, by0, bx1, by1])) and bx1 > bx0 and by1 > by0):
            raise CoverageError(f"bounds_m must be a finite (min_x, min_y, max_x, max_y), got {bounds_m}")
        j0 = int(np.floor((bx0 - x0) / resolution_m))
        i0 = int(np.floor((by0 - y0) / resolution_m))
        nx = int(np.ceil((bx1 - x0) / resolution_m)) - j0
        ny = int(np.ceil((by1 - y0) / resolution_m)) - i0
        x0 += j0 * resolution_m
        y0 += i0 * resolution_m
    xs = (x0 + (np.arange(nx) + 0.5) * resolution_m).astype(np.float64)
    ys = (y0 + (np.arange(ny) + 0.5) * resolution_m).astype(np.float64)
    return x0, y0, xs, ys


def make_grid(
    field: Field, resolution_m: float = DEFAULT_RESOLUTION_M, pad_m: float = 10.0,
    bounds_m: tuple[float, float, float, float] | None = None,
) -> CoverageGrid:
    """Raster the field: which cells are inside it and which are excluded.

    ``bounds_m`` (min_x, min_y, max_x, max_y) restricts the raster to a window; its
    cells are those of the whole-field raster (same lattice), so counts agree.
    """
    x0, y0, xs, ys = grid_axes(field, resolution_m, pad_m, bounds_m)
    ny, nx = ys.size, xs.size
    in_field = polygon_mask(field.boundary, xs, ys)
    excluded = np.zeros_like(in_field)
    for ob in field.obstacles:
        cx, cy = ob.center_m
        jj = slice(*np.searchsorted(xs, [cx - ob.radius_m, cx + ob.radius_m]))
        ii = slice(*np.searchsorted(ys, [cy - ob.radius_m, cy + ob.radius_m]))
        gx, gy = np.meshgrid(xs[jj], ys[ii])
        excluded[ii, jj] |= (gx - cx) ** 2 + (gy - cy) ** 2 <= ob.radius_m**2
    for zone in field.no_spray_zones:
        excluded |= polygon_mask(zone, xs, ys)
    return CoverageGrid(x0, y0, resolution_m, (ny, nx), in_field, excluded, field.area_m2)


def _capsule_spans(
    grid: CoverageGrid, a: FloatArray, b: FloatArray, r: float
) -> tuple[IntArray, IntArray, IntArray]:
    """Row spans of the cells whose centre is within ``r`` of segments a-b ((S, 2) each).

    Per segment and raster row, the capsule (segment grown by ``r``) cuts the row's
    centre line in one interval: the hull of the two end discs' chords and of the
    straight band's chord. Returns (row, first column, last column) per span.
    """
    res = grid.resolution_m
    ny, nx = grid.shape
    ylo = np.minimum(a[:, 1], b[:, 1]) - r
    yhi = np.maximum(a[:, 1], b[:, 1]) + r
    i_lo = np.maximum(np.ceil((ylo - grid.y0_m) / res - 0.5), 0).astype(np.int64)
    i_hi = np.minimum(np.floor((yhi - grid.y0_m) / res - 0.5), ny - 1).astype(np.int64)
    cnt = np.maximum(i_hi - i_lo + 1, 0)
    seg = np.repeat(np.arange(a.shape[0]), cnt)
    rows = i_lo[seg] + np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    y = grid.y0_m + (rows + 0.5) * res
    ax, ay, bx, by = a[seg, 0], a[seg, 1], b[seg, 0], b[seg, 1]
    lo = np.full(y.shape, np.inf)
    hi = np.full(y.shape, -np.inf)
    for px, py in ((ax, ay), (bx, by)):
        w2 = r * r - (y - py) ** 2
        ok = w2 >= 0.0
        w = np.sqrt(np.where(ok, w2, 0.0))
        lo = np.where(ok, np.minimum(lo, px - w), lo)
        hi = np.where(ok, np.maximum(hi, px + w), hi)
    dx, dy = bx - ax, by - ay
    l2 = dx * dx + dy * dy
    rl = r * np.sqrt(l2)
    q = (y - ay) * dy  # projection parameter t * l2 = (x - ax) dx + q, in [0, l2]
    m = dx * (y - ay)  # perpendicular: |m - dy (x - ax)| <= r |d|
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = ax - q / dx, ax + (l2 - q) / dx
        c1, c2 = ax + (m - rl) / dy, ax + (m + rl) / dy
    t_all = (q >= 0.0) & (q <= l2)
    tlo = np.where(dx != 0.0, np.minimum(t1, t2), np.where(t_all, -np.inf, np.inf))
    thi = np.where(dx != 0.0, np.maximum(t1, t2), np.where(t_all, np.inf, -np.inf))
    c_all = np.abs(m) <= rl
    clo = np.where(dy != 0.0, np.minimum(c1, c2), np.where(c_all, -np.inf, np.inf))
    chi = np.where(dy != 0.0, np.maximum(c1, c2), np.where(c_all, np.inf, -np.inf))
    slo, shi = np.maximum(tlo, clo), np.minimum(thi, chi)
    band = (l2 > 0.0) & (slo <= shi)
    lo = np.where(band, np.minimum(lo, slo), lo)
    hi = np.where(band, np.maximum(hi, shi), hi)
    keep = np.isfinite(lo) & np.isfinite(hi)
    j_lo = np.maximum(np.ceil((lo[keep] - grid.x0_m) / res - 0.5), 0)
    j_hi = np.minimum(np.floor((hi[keep] - grid.x0_m) / res - 0.5), nx - 1)
    ok = j_lo <= j_hi
    return rows[keep][ok], j_lo[ok].astype(np.int64), j_hi[ok].astype(np.int64)


def _pass_window(grid: CoverageGrid, polyline_m: FloatArray, radius_m: float) -> tuple[int, int, BoolArray]:
    """(first row, first column, local mask) of the cells covered by one pass."""
    pts = np.asarray(polyline_m, dtype=np.float64)
    if len(pts) >= 2:
        simplified = np.asarray(LineString(pts).simplify(_SIMPLIFY_TOLERANCE_M).coords)
        pts = simplified if len(simplified) >= 2 else pts[[0, -1]]
    a, b = (pts, pts) if len(pts) == 1 else (pts[:-1], pts[1:])
    rows, j_lo, j_hi = _capsule_spans(grid, a, b, radius_m)
    if rows.size == 0:
        return 0, 0, np.zeros((0, 0), dtype=np.bool_)
    r0, c0 = int(rows.min()), int(j_lo.min())
    nr, nc = int(rows.max()) - r0 + 1, int(j_hi.max()) - c0 + 1
    # Union of the spans of a row: +1 at each start, -1 after each end, running sum > 0.
    width = nc + 1
    idx_start = (rows - r0) * width + (j_lo - c0)
    idx_stop = (rows - r0) * width + (j_hi - c0 + 1)
    diff = np.bincount(idx_start, minlength=nr * width) - np.bincount(idx_stop, minlength=nr * width)
    local = np.cumsum(diff.reshape(nr, width), axis=1)[:, :nc] > 0
    return r0, c0, local


def pass_mask(grid: CoverageGrid, polyline_m: FloatArray, radius_m: float) -> BoolArray:
    """Cells covered by one pass (union of discs along the polyline)."""
    mask = np.zeros(grid.shape, dtype=np.bool_)
    r0, c0, local = _pass_window(grid, polyline_m, radius_m)
    mask[r0:r0 + local.shape[0], c0:c0 + local.shape[1]] = local
    return mask


def coverage_counts(grid: CoverageGrid, tracks: Iterable[SprayTrack]) -> IntArray:
    """Per cell, the number of distinct passes that covered it."""
    counts = np.zeros(grid.shape, dtype=np.int16)
    for track in tracks:
        for runs in track.passes():
            if len(runs) == 1:
                r0, c0, local = _pass_window(grid, runs[0], track.radius_m)
                counts[r0:r0 + local.shape[0], c0:c0 + local.shape[1]] += local
                continue
            windows = [_pass_window(grid, poly, track.radius_m) for poly in runs]
            windows = [w for w in windows if w[2].size]
            if not windows:
                continue
            r0 = min(w[0] for w in windows)
            c0 = min(w[1] for w in windows)
            r1 = max(w[0] + w[2].shape[0] for w in windows)
            c1 = max(w[1] + w[2].shape[1] for w in windows)
            union = np.zeros((r1 - r0, c1 - c0), dtype=np.bool_)
            for wr, wc, local in windows:  # the pass covers a cell once, whichever of its runs do
                union[wr - r0:wr - r0 + local.shape[0], wc - c0:wc - c0 + local.shape[1]] |= local
            counts[r0:r1, c0:c1] += union
    return counts


@dataclass(frozen=True)
class CoverageStats:
    """Coverage summary. Percentages are of the whole field area (m^2)."""

    field_area_m2: float
    sprayable_area_m2: float
    over_spray_m2: float
    under_spray_m2: float
    outside_m2: float

    @property
    def over_spray_pct(self) -> float:
        """Over-sprayed share of the field (%)."""
        return 100.0 * self.over_spray_m2 / self.field_area_m2

    @property
    def under_spray_pct(self) -> float:
        """Under-sprayed share of the field (%)."""
        return 100.0 * self.under_spray_m2 / self.field_area_m2


def coverage_stats(grid: CoverageGrid, counts: IntArray) -> CoverageStats:
    """Over-, under- and outside-spray areas from a count raster."""
    if counts.shape != grid.shape:
        raise CoverageError(f"counts shape {counts.shape} does not match grid {grid.shape}")
    sprayable = grid.in_field & ~grid.excluded
    a = grid.cell_area_m2
    return CoverageStats(
        field_area_m2=grid.field_area_m2,
        sprayable_area_m2=float(np.count_nonzero(sprayable)) * a,
        over_spray_m2=float(np.count_nonzero(sprayable & (counts >= 2))) * a,
        under_spray_m2=float(np.count_nonzero(sprayable & (counts == 0))) * a,
        outside_m2=float(np.count_nonzero(~grid.in_field & (counts >= 1))) * a,
    )

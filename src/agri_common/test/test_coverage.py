"""Tests of the coverage raster: polygon fill, windows, swath counting, statistics."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon

from agri_common.coverage import (
    SprayTrack,
    coverage_counts,
    coverage_stats,
    make_grid,
    pass_mask,
    polygon_mask,
)
from agri_common.errors import CoverageError
from agri_common.field import field_from_dict


def _rect_field(obstacles: list[dict[str, object]] | None = None) -> object:
    return field_from_dict({"name": "rect", "boundary": [[0, 0], [30, 0], [30, 12], [0, 12]],
                            "obstacles": obstacles or []})


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(-5, 5), st.floats(-5, 5)), min_size=3, max_size=8))
def test_polygon_mask_matches_shapely(points: list[tuple[float, float]]) -> None:
    poly = Polygon(points)
    if not poly.is_valid or poly.area < 1e-3:
        poly = poly.convex_hull
        if not isinstance(poly, Polygon) or poly.area < 1e-3:
            return
    xs = np.arange(-6, 6, 0.1) + 0.05 + 1e-7  # keep centres off the (float) vertices
    ys = np.arange(-6, 6, 0.1) + 0.05 + 1e-7
    gx, gy = np.meshgrid(xs, ys)
    ref = shapely.contains_xy(poly, gx, gy)
    mask = polygon_mask(poly, xs, ys)
    # Only centres within rounding of an edge may differ.
    diff = mask != ref
    if diff.any():
        d = shapely.distance(poly.exterior, shapely.points(gx[diff], gy[diff]))
        assert np.all(d < 1e-6)


def test_polygon_mask_with_a_hole() -> None:
    outer = [(0, 0), (10, 0), (10, 10), (0, 10)]
    hole = [(4, 4), (6, 4), (6, 6), (4, 6)]
    xs = ys = np.arange(0, 10, 1.0) + 0.5
    mask = polygon_mask(Polygon(outer, [hole]), xs, ys)
    assert mask.sum() == 100 - 4
    assert not mask[4, 4]
    assert not mask[5, 5]
    assert mask[0, 0]


def test_window_uses_the_same_lattice() -> None:
    field = _rect_field([{"name": "t", "center": [15, 6], "radius_m": 2.0}])
    full = make_grid(field)
    win = make_grid(field, bounds_m=(10.03, 2.0, 20.0, 9.96))
    j0 = round((win.x0_m - full.x0_m) / full.resolution_m)
    i0 = round((win.y0_m - full.y0_m) / full.resolution_m)
    sl = (slice(i0, i0 + win.shape[0]), slice(j0, j0 + win.shape[1]))
    np.testing.assert_array_equal(win.in_field, full.in_field[sl])
    np.testing.assert_array_equal(win.excluded, full.excluded[sl])
    track = SprayTrack(0, np.array([[0.0, 6.0], [30.0, 6.0]]), np.array([True, True]))
    np.testing.assert_array_equal(coverage_counts(win, [track]), coverage_counts(full, [track])[sl])


def test_bad_grid_inputs() -> None:
    with pytest.raises(CoverageError, match="resolution_m"):
        make_grid(_rect_field(), resolution_m=0.0)
    with pytest.raises(CoverageError, match="bounds_m"):
        make_grid(_rect_field(), bounds_m=(5.0, 0.0, 1.0, 1.0))
    with pytest.raises(CoverageError, match="NaN"):
        SprayTrack(0, np.array([[0.0, np.nan]]), np.array([True]))


def test_abutting_swaths_cover_once_and_overlap_counts_twice() -> None:
    field = _rect_field()
    grid = make_grid(field)
    lanes = [SprayTrack(i, np.array([[0.0, y], [30.0, y]]), np.array([True, True]))
             for i, y in enumerate((3.0, 9.0))]
    stats = coverage_stats(grid, coverage_counts(grid, lanes))
    assert stats.over_spray_m2 == 0.0
    assert stats.under_spray_m2 == 0.0
    assert stats.sprayable_area_m2 == pytest.approx(360.0)
    moved = [lanes[0], SprayTrack(1, np.array([[0.0, 8.0], [30.0, 8.0]]), np.array([True, True]))]
    stats = coverage_stats(grid, coverage_counts(grid, moved))
    assert stats.over_spray_m2 == pytest.approx(30.0, rel=0.02)  # a 1 m overlap band along 30 m
    assert stats.under_spray_m2 == pytest.approx(30.0, rel=0.02)  # and a 1 m gap at the top
    assert stats.over_spray_pct == pytest.approx(100 * stats.over_spray_m2 / 360.0)


def test_one_drone_two_passes_is_over_spray_but_one_pass_is_not() -> None:
    field = _rect_field()
    grid = make_grid(field)
    xy = np.array([[0.0, 3.0], [10.0, 3.0], [20.0, 3.0], [10.0, 3.0], [5.0, 3.0]])
    once = SprayTrack(0, xy[:3], np.array([True, True, True]))
    back = SprayTrack(0, xy, np.array([True, True, False, True, True]))  # out to 20 m, back spraying 10 -> 5
    assert coverage_stats(grid, coverage_counts(grid, [once])).over_spray_m2 == 0.0
    assert coverage_stats(grid, coverage_counts(grid, [back])).over_spray_m2 > 0.0
    assert len(list(back.passes())) == 2  # it came back the other way: a second pass


def test_a_valve_that_reopens_where_it_closed_resumes_the_pass() -> None:
    field = _rect_field()
    grid = make_grid(field)
    # a stop at x = 15 (the valve shut while the drone waited, moved 0.3 m and reopened there) ...
    stop = np.array([[0.0, 3.0], [15.0, 3.0], [15.2, 3.1], [15.3, 3.0], [30.0, 3.0]])
    held = SprayTrack(0, stop, np.array([True, True, False, True, True]))
    assert len(list(held.passes())) == 1
    assert coverage_stats(grid, coverage_counts(grid, [held])).over_spray_m2 == 0.0
    # reopened 2 m behind where it closed (a rewind that opened early): the 2 m are sprayed twice
    early = np.array([[0.0, 3.0], [15.0, 3.0], [12.0, 3.0], [13.0, 3.0], [30.0, 3.0]])
    rewound = SprayTrack(0, early, np.array([True, True, False, True, True]))
    assert len(list(rewound.passes())) == 2
    assert coverage_stats(grid, coverage_counts(grid, [rewound])).over_spray_m2 > 0.0
    # a valve shut for 2 m of a pass: one pass (no ground dosed twice), nothing missed (the discs reach over)
    skip = np.array([[0.0, 3.0], [14.0, 3.0], [15.0, 3.0], [16.0, 3.0], [30.0, 3.0]])
    skipped = SprayTrack(0, skip, np.array([True, True, False, True, True]))
    assert len(list(skipped.passes())) == 1
    stats = coverage_stats(grid, coverage_counts(grid, [skipped]))
    assert stats.over_spray_m2 == 0.0
    # shut for 8 m (more than the 3 m radius): two passes, and the ground between them is missed
    far = np.array([[0.0, 3.0], [11.0, 3.0], [15.0, 3.0], [19.0, 3.0], [30.0, 3.0]])
    gap = SprayTrack(0, far, np.array([True, True, False, True, True]))
    assert len(list(gap.passes())) == 2
    assert coverage_stats(grid, coverage_counts(grid, [gap])).under_spray_m2 > 0.0


def test_obstacle_cells_are_excluded() -> None:
    field = _rect_field([{"name": "t", "center": [15, 6], "radius_m": 2.0}])
    grid = make_grid(field)
    stats = coverage_stats(grid, coverage_counts(grid, []))
    assert stats.sprayable_area_m2 == pytest.approx(360.0 - np.pi * 4.0, rel=0.01)
    assert stats.under_spray_m2 == pytest.approx(stats.sprayable_area_m2)


def test_pass_mask_is_a_capsule() -> None:
    grid = make_grid(_rect_field())
    mask = pass_mask(grid, np.array([[10.0, 6.0], [20.0, 6.0]]), 3.0)
    area = mask.sum() * grid.cell_area_m2
    assert area == pytest.approx(10.0 * 6.0 + np.pi * 9.0, rel=0.01)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(2, 28), st.floats(2, 10)), min_size=1, max_size=6), st.floats(0.5, 3.0))
def test_pass_mask_equals_the_distance_rule(points: list[tuple[float, float]], radius: float) -> None:
    grid = make_grid(_rect_field(), pad_m=4.0)
    pts = np.array(points)
    mask = pass_mask(grid, pts, radius)
    xs, ys = grid.centers()
    gx, gy = np.meshgrid(xs, ys)
    geom = shapely.LineString(pts) if len(pts) > 1 and shapely.LineString(pts).length > 0 else shapely.Point(pts[0])
    dist = shapely.distance(geom, shapely.points(gx.ravel(), gy.ravel())).reshape(gx.shape)
    clear = np.abs(dist - radius) > 0.005  # away from the rim (simplification tolerance 2 mm)
    np.testing.assert_array_equal(mask[clear], (dist <= radius)[clear])


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.floats(1.0, 27.0), st.floats(0.05, 2.9)), min_size=1, max_size=4))
def test_valve_gaps_shorter_than_the_radius_never_count_a_straight_pass_twice(
    gaps: list[tuple[float, float]]
) -> None:
    field = _rect_field()
    grid = make_grid(field)
    xy = np.stack([np.linspace(0.0, 30.0, 301), np.full(301, 3.0)], axis=1)  # 0.1 m samples along y = 3
    spray = np.ones(301, dtype=np.bool_)
    for start, length in gaps:  # the valve shut over [start, start + length)
        spray[(xy[:, 0] >= start) & (xy[:, 0] < start + length)] = False
    spray[[0, -1]] = True
    off = np.diff(np.concatenate(([0], (~spray).astype(np.int8), [0])))
    assume(bool(np.all(np.flatnonzero(off == -1) - np.flatnonzero(off == 1) < 29)))  # merged gaps < 2.9 m
    split = coverage_counts(grid, [SprayTrack(0, xy, spray)])
    whole = coverage_counts(grid, [SprayTrack(0, xy, np.ones(301, dtype=np.bool_))])
    assert int(split.max()) <= 1  # one pass, however often the valve shut
    assert np.all(split <= whole)  # and no ground the unbroken pass does not cover

"""The coverage bound: soundness against continuous geometry, against real plans, and the CLI."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from agri_analysis.bench_coverage_bound import DEFAULT_FIELD, main
from agri_analysis.coverage_bound import CoverageBound, coverage_bound, formation_lanes
from agri_analysis.errors import BoundError
from agri_common.coverage import SprayTrack, coverage_counts, coverage_stats, make_grid
from agri_common.field import Field, field_from_dict, load_field

R = 3.0


def _pole_field(x: float = 30.0, y: float = 15.0, radius: float = 0.5, margin: float = 1.0) -> Field:
    """One pass of five lanes (y = 3 ... 27) and a pole."""
    return field_from_dict({"name": "pole", "keepout_margin_m": margin,
                            "boundary": [[0, 0], [60, 0], [60, 30], [0, 30]],
                            "obstacles": [{"name": "pole", "center": [x, y], "radius_m": radius}]})


def _b_cells(bound: CoverageBound) -> np.ndarray:
    """Centres of the clear lanes' sprayable cells (the bound's B), recomputed from the lanes."""
    xs, ys = bound.grid.centers()
    gx, gy = np.meshgrid(xs, ys)
    sprayable = bound.grid.in_field & ~bound.grid.excluded
    inb = np.zeros(bound.grid.shape, dtype=bool)
    for ln in bound.lanes:
        if ln.clear:
            (ax, ay), (bx, by) = ln.start_m, ln.end_m
            t = np.clip(((gx - ax) * (bx - ax) + (gy - ay) * (by - ay)) / ((bx - ax) ** 2 + (by - ay) ** 2), 0, 1)
            inb |= np.hypot(gx - ax - t * (bx - ax), gy - ay - t * (by - ay)) <= R
    inb &= sprayable
    return np.column_stack([gx[inb], gy[inb]])


def test_a_field_without_obstacles_has_no_hard_ground() -> None:
    fld = field_from_dict({"name": "open", "boundary": [[0, 0], [60, 0], [60, 30], [0, 30]]})
    bound = coverage_bound(fld)
    assert all(ln.clear for ln in bound.lanes)
    assert len(bound.lanes) == 5
    assert bound.hard_area_m2 == 0.0
    assert not bound.regions
    assert np.all(bound.over_min_m2 == 0.0)


def test_lanes_are_the_passes_offset_by_the_spray_diameter() -> None:
    lanes = formation_lanes(_pole_field())
    ys = sorted(round(ln.start_m[1], 6) for ln in lanes)
    assert ys == [3.0, 9.0, 15.0, 21.0, 27.0]
    assert [ln.clear for ln in sorted(lanes, key=lambda ln: ln.start_m[1])] == [True, True, False, True, True]


def test_a_pole_on_a_lane_leaves_hard_slivers_beside_it_symmetric() -> None:
    """A disc kept inside the blocked lane's swath, centred 1.5 m from the pole, cannot reach the
    swath's edges beside the pole: those slivers cost over-spray or stay unsprayed."""
    bound = coverage_bound(_pole_field())
    assert bound.hard_area_m2 > 0.1
    assert len(bound.regions) == 1
    assert bound.regions[0].nearest_obstacle == "pole"
    xs, ys = bound.grid.centers()
    ii, jj = np.nonzero(bound.hard)
    assert np.all(np.hypot(xs[jj] - 30.0, ys[ii] - 15.0) <= 1.5 + 2 * R)
    # mirror images about the lane line (y = 15) and the pole's cross line (x = 30)
    pts = {(round(float(xs[j]), 2), round(float(ys[i]), 2)) for i, j in zip(ii, jj, strict=True)}
    assert all((round(60.0 - x, 2), y) in pts and (x, round(30.0 - y, 2)) in pts for x, y in pts)
    assert bound.over_min_at(0.0) > 0.0
    assert bound.over_min_at(bound.hard_area_m2) == 0.0
    assert np.all(np.diff(bound.over_min_m2) <= 1e-12)


def test_a_larger_margin_leaves_more_hard_ground() -> None:
    small, large = coverage_bound(_pole_field(margin=0.5)), coverage_bound(_pole_field(margin=1.5))
    assert large.hard_area_m2 > small.hard_area_m2
    assert large.over_min_at(0.0) >= small.over_min_at(0.0)


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(x=st.floats(20.0, 40.0), y=st.floats(12.0, 18.0), radius=st.floats(0.3, 2.0), seed=st.integers(0, 2**31))
def test_every_hard_cell_costs_what_the_bound_says_for_any_centre(x: float, y: float, radius: float,
                                                                  seed: int) -> None:
    """Continuous check of the raster argument: every point outside the keep-out within r of a hard
    cell has a disc covering at least the cell's cost of B (and so some of it)."""
    fld = _pole_field(x, y, radius)
    bound = coverage_bound(fld)
    b_tree = cKDTree(_b_cells(bound))
    xs, ys = bound.grid.centers()
    ii, jj = np.nonzero(bound.hard)
    rng = np.random.default_rng(seed)
    keep = fld.keepout_radius_m(fld.obstacles[0])
    for k in rng.choice(ii.size, size=min(ii.size, 25), replace=False) if ii.size else []:
        p = np.array([xs[jj[k]], ys[ii[k]]])
        ang, rad = rng.uniform(0, 2 * math.pi, 600), R * np.sqrt(rng.uniform(0, 1, 600))
        q = p + np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
        q = q[np.hypot(q[:, 0] - x, q[:, 1] - y) >= keep]
        covered = np.array([len(c) for c in b_tree.query_ball_point(q, R)])
        assert np.all(covered * bound.grid.cell_area_m2 >= bound.hard_cost_m2[ii[k], jj[k]] - 1e-9)
        assert np.all(covered > 0)


def _lane_track(y: float, spray: bool = True) -> np.ndarray:
    xs = np.arange(-4.0, 64.0, 0.05)
    return np.column_stack([xs, np.full_like(xs, y)])


def _hugging_track(y: float, cx: float, cy: float, keep: float, side: float) -> np.ndarray:
    """Along the lane, round the keep-out's half on ``side`` (+1 above, -1 below)."""
    xs = np.arange(-4.0, 64.0, 0.02)
    dx = np.clip(xs - cx, -keep, keep)
    ys = np.where(np.abs(xs - cx) < keep, cy + side * np.sqrt(keep**2 - dx**2), y)
    return np.column_stack([xs, np.maximum(ys, y) if side > 0 else np.minimum(ys, y)])


@pytest.mark.parametrize("valve_off_near_pole", [False, True])
@pytest.mark.parametrize("sides", [(1.0,), (-1.0,), (1.0, -1.0)])
def test_real_plans_over_spray_at_least_the_bound(valve_off_near_pole: bool, sides: tuple[float, ...]) -> None:
    """Plans that keep the clear lanes exactly, with the blocked drone hugging the keep-out on one
    side (and, for both sides, a second pass round the other half): the coverage raster's
    over-spray is never below the bound at the plan's under-spray."""
    fld = _pole_field(radius=1.0)
    bound = coverage_bound(fld)
    keep = fld.keepout_radius_m(fld.obstacles[0]) + 0.01
    tracks = []
    for i, y in enumerate((3.0, 9.0, 21.0, 27.0)):
        xy = _lane_track(y)
        tracks.append(SprayTrack(i, xy, (xy[:, 0] >= 0) & (xy[:, 0] <= 60)))
    for k, side in enumerate(sides):
        xy = _hugging_track(15.0, 30.0, 15.0, keep, side)
        if k:  # the second pass: only round the keep-out
            xy = xy[np.abs(xy[:, 0] - 30.0) <= keep + 0.5]
        spray = (xy[:, 0] >= 0) & (xy[:, 0] <= 60)
        if valve_off_near_pole:
            spray &= np.abs(xy[:, 0] - 30.0) > 1.0
        tracks.append(SprayTrack(4 + k, xy, spray))
    grid = make_grid(fld)
    stats = coverage_stats(grid, coverage_counts(grid, tracks))
    assert stats.over_spray_m2 >= bound.over_min_at(stats.under_spray_m2) - 1e-9
    assert stats.under_spray_m2 >= bound.under_min_at(stats.over_spray_m2) - 1e-9
    if len(sides) == 2 and not valve_off_near_pole:  # round both sides: the bound is not idle
        assert stats.under_spray_m2 < bound.hard_area_m2
        assert bound.over_min_at(stats.under_spray_m2) > 0


def test_the_paper_simulation_field_puts_0_05_percent_beyond_reach() -> None:
    """#4's target on the paper's simulation field, with its clear lanes kept: under-spray within
    0.05 % forces more than 0.05 % of over-spray, and the other way round (the water tower)."""
    fld = load_field(DEFAULT_FIELD)
    bound = coverage_bound(fld)
    target = 0.0005 * fld.area_m2
    assert sum(not ln.clear for ln in bound.lanes) == 6
    assert bound.over_min_at(target) > target
    assert bound.under_min_at(target) > target
    assert {r.nearest_obstacle for r in bound.regions} == {"tree", "water_tower", "pylon"}


def test_bad_formation_parameters_are_refused() -> None:
    with pytest.raises(BoundError, match="n_drones"):
        coverage_bound(_pole_field(), n_drones=0)
    with pytest.raises(BoundError, match="resolution_m"):
        coverage_bound(_pole_field(), resolution_m=1.0)


def test_cli_writes_json_and_plot(tmp_path: Path) -> None:
    fld = tmp_path / "pole.yaml"
    fld.write_text("name: pole\nkeepout_margin_m: 1.0\nboundary: [[0, 0], [60, 0], [60, 30], [0, 30]]\n"
                   "obstacles:\n  - {name: pole, center: [30, 15], radius_m: 0.5}\n", encoding="utf-8")
    out = tmp_path / "out" / "bound.json"
    assert main(["--json", str(out), "--field", str(fld), "--png", str(tmp_path / "png")]) == 0
    doc = json.loads(out.read_text(encoding="utf-8"))
    assert doc["clear_lanes"] == 4
    assert doc["hard_area_m2"] > 0
    assert doc["regions"][0]["nearest_obstacle"] == "pole"
    assert doc["target_reachable"] is True
    assert (tmp_path / "png" / "coverage_bound.png").stat().st_size > 10_000


def test_cli_bad_field_exits_2_and_writes_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nboundary: [[0, 0], [1, 0]]\n", encoding="utf-8")
    out = tmp_path / "bound.json"
    assert main(["--json", str(out), "--field", str(bad)]) == 2
    assert not out.exists()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "bad.yaml" in err[0]

"""The compiled per-point checks (path_kernels) against their plain numpy formulations."""

from __future__ import annotations

import itertools
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Point, Polygon

from agri_common.field import Field, Obstacle
from agri_planner.apf_legs import segments_clear_of_bands
from agri_planner.planner import keepout_entries

coords = st.floats(-60, 60)
discs = st.lists(st.tuples(coords, coords, st.floats(0.5, 12.0)), min_size=1, max_size=5)
walks = st.lists(st.tuples(coords, coords), min_size=2, max_size=40)


def _plain_keepout(obs: np.ndarray, pts: np.ndarray) -> tuple[int, float]:
    """Entries (inside, predecessor not) and least clearance, with full numpy arrays."""
    d = np.hypot(pts[:, None, 0] - obs[None, :, 0], pts[:, None, 1] - obs[None, :, 1]) - obs[None, :, 2]
    inside = d < 0
    prev = np.zeros_like(inside)
    prev[1:] = inside[:-1]
    return int(np.count_nonzero(inside & ~prev)), float(d.min())


def _dense(walk: list[tuple[float, float]]) -> np.ndarray:
    """The walk sampled every ~0.5 m, so it enters and leaves discs point by point."""
    w = np.asarray(walk, dtype=np.float64)
    out = [w[:1]]
    for a, b in itertools.pairwise(w):
        n = max(1, math.ceil(math.hypot(*(b - a)) / 0.5))
        out.append(a + (b - a) * (np.arange(1, n + 1)[:, None] / n))
    return np.concatenate(out)


@settings(max_examples=60, deadline=None)
@given(discs, walks)
def test_keepout_scan_is_the_plain_count(
    obs_rows: list[tuple[float, float, float]], walk: list[tuple[float, float]]
) -> None:
    boundary = Polygon([(-200, -200), (200, -200), (200, 200), (-200, 200)])
    obstacles = tuple(Obstacle(f"o{k}", (x, y), r) for k, (x, y, r) in enumerate(obs_rows))
    fld = Field(boundary, obstacles=obstacles, keepout_margin_m=0.5, source="t.yaml")
    pts = _dense(walk)
    obs = np.array([[*o.center_m, fld.keepout_radius_m(o)] for o in obstacles])
    entries, clearance = keepout_entries(fld, pts)
    want_entries, want_clearance = _plain_keepout(obs, pts)
    d = np.hypot(pts[:, None, 0] - obs[None, :, 0], pts[:, None, 1] - obs[None, :, 1]) - obs[None, :, 2]
    if np.all(np.abs(d) > 1e-12):  # no point on a surface to rounding
        assert entries == want_entries
    assert abs(clearance - want_clearance) <= 1e-12


def test_keepout_scan_counts_each_entry_of_each_disc() -> None:
    fld = Field(Polygon([(-50, -50), (50, -50), (50, 50), (-50, 50)]),
                obstacles=(Obstacle("a", (0.0, 0.0), 2.0), Obstacle("b", (10.0, 0.0), 2.0)),
                keepout_margin_m=1.0, source="t.yaml")
    x = np.linspace(-10.0, 20.0, 301)
    line = np.column_stack([x, np.zeros_like(x)])
    there_and_back = np.concatenate([line, line[::-1]])
    entries, clearance = keepout_entries(fld, there_and_back)
    assert entries == 4  # both discs, both ways
    assert clearance == -3.0  # the centre of a disc of keep-out radius 3 is sampled
    assert keepout_entries(fld, np.array([[30.0, 30.0], [31.0, 30.0]]))[0] == 0


@settings(max_examples=60, deadline=None)
@given(discs, walks, st.floats(0.0, 3.0))
def test_segments_clear_is_the_closest_point_test(
    obs_rows: list[tuple[float, float, float]], walk: list[tuple[float, float]], rho0: float
) -> None:
    obs = np.asarray(obs_rows, dtype=np.float64)
    w = np.asarray(walk, dtype=np.float64)
    got = segments_clear_of_bands(w[:-1], w[1:], obs, rho0)
    for k, (a, b) in enumerate(itertools.pairwise(w)):
        seg_d = [Point(c[:2]).distance(_segment(a, b)) - c[2] for c in obs]
        margin = min(seg_d) - rho0
        if abs(margin) > 1e-9:
            assert bool(got[k]) == (margin >= 0)


def _segment(a: np.ndarray, b: np.ndarray) -> Point | LineString:
    # shapely's distance to a segment of subnormal length is inf (hypothesis found 2.2e-311 m): a point then
    return Point(a) if float(np.hypot(*(b - a))) < 1e-12 else LineString([a, b])

"""A* baseline: optimal on an open grid, avoids keep-outs, raises when unreachable."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import box

from agri_planner.astar import build_grid, plan_astar
from agri_planner.errors import PlannerError


def _length(p: np.ndarray) -> float:
    return float(np.sum(np.hypot(*np.diff(p, axis=0).T)))


def test_open_grid_paths_have_octile_length() -> None:
    grid = build_grid(box(0, 0, 20, 20), np.zeros((0, 3)), 0.5)
    assert _length(plan_astar((1.0, 1.0), (15.0, 1.0), grid)) == pytest.approx(14.0)
    # 10 m east and 4 m north: 8 straight cells + 8 diagonal cells of 0.5 m.
    assert _length(plan_astar((1.0, 1.0), (11.0, 5.0), grid)) == pytest.approx(0.5 * (12 + 8 * math.sqrt(2)))


def test_path_goes_around_a_disc_and_is_near_optimal() -> None:
    obs = np.array([[10.0, 10.0, 3.0]])
    grid = build_grid(box(0, 0, 20, 20), obs, 0.5)
    path = plan_astar((2.0, 10.0), (18.0, 10.0), grid)
    d = np.hypot(path[:, 0] - 10, path[:, 1] - 10)
    assert d.min() > 3.0
    # Segments between centres stay out too: sample them densely.
    t = np.linspace(0, 1, 11)[:, None, None]
    dense = (path[:-1] + t * (path[1:] - path[:-1])).reshape(-1, 2)
    assert np.hypot(dense[:, 0] - 10, dense[:, 1] - 10).min() > 3.0
    r = 3.0 + 0.5 * math.sqrt(2) / 2
    geodesic = 2 * math.sqrt(8**2 - r**2) + r * (math.pi - 2 * math.acos(r / 8))
    assert geodesic <= _length(path) <= 1.1 * geodesic


def test_unreachable_goal_raises() -> None:
    region = box(0, 0, 20, 20).difference(box(9, -1, 10, 21))  # a wall cuts the region
    grid = build_grid(region, np.zeros((0, 3)), 0.5)
    with pytest.raises(PlannerError, match="unreachable"):
        plan_astar((2.0, 10.0), (18.0, 10.0), grid)


def test_blocked_start_far_from_free_space_raises() -> None:
    grid = build_grid(box(0, 0, 20, 20), np.array([[10.0, 10.0, 5.0]]), 0.5)
    with pytest.raises(PlannerError, match="start"):
        plan_astar((10.0, 10.0), (18.0, 18.0), grid)

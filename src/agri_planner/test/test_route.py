"""Boustrophedon route: pass spacing, clipping, automatic angle, turns within the margin."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from agri_common.field import Field
from agri_planner.errors import PlannerConfigError, PlannerError
from agri_planner.route import LegKind, RouteConfig, auto_pass_angle, build_route, count_passes

RECT = Field(Polygon([(0, 0), (150, 0), (150, 90), (0, 90)]), source="rect.yaml")


def _passes(route):  # (start, end) of each run of PASS legs
    tg = route.targets_xy_m
    out, start = [], None
    for k, kind in enumerate(route.leg_kinds):
        if kind is LegKind.PASS and start is None:
            start = tg[k]
        if kind is not LegKind.PASS and start is not None:
            out.append((start, tg[k]))
            start = None
    if start is not None:
        out.append((start, tg[-1]))
    return out


def test_intermediate_pass_targets_are_evenly_spaced() -> None:
    route = build_route(RECT, RouteConfig(pass_target_spacing_m=15.0))
    tg = route.targets_xy_m
    steps = [np.hypot(*(tg[k + 1] - tg[k])) for k, kind in enumerate(route.leg_kinds) if kind is LegKind.PASS]
    assert len(steps) == 3 * 10
    np.testing.assert_allclose(steps, 15.0)


def test_paper_field_has_three_passes_30m_apart_over_the_whole_length() -> None:
    route = build_route(RECT, RouteConfig())
    assert route.swath_m == 30.0
    assert route.pass_angle_rad == 0.0
    passes = _passes(route)
    assert [float(a[1]) for a, _ in passes] == pytest.approx([15.0, 45.0, 75.0])
    assert [float(v) for a, b in passes for v in (a[0], b[0])] == pytest.approx([0, 150, 150, 0, 0, 150])
    np.testing.assert_allclose(route.targets_xy_m[0], [0.0, 15.0])  # starts at the first pass start


def test_turns_stay_outside_the_field_within_the_margin() -> None:
    cfg = RouteConfig(turn_margin_m=20.0)
    route = build_route(RECT, cfg)
    tg = route.targets_xy_m
    for k, kind in enumerate(route.leg_kinds):
        if kind is LegKind.TURN:
            for p in (tg[k], tg[k + 1]):
                d_out = RECT.boundary.exterior.distance(Point(p))
                assert not RECT.boundary.contains(Point(p)) or d_out < 1e-9
    excursion = max(RECT.boundary.distance(Point(p)) for p in tg)
    assert excursion == pytest.approx(cfg.runout_m + cfg.swath_m / 2, abs=1e-6)
    assert excursion <= cfg.turn_margin_m


def test_too_small_turn_margin_raises() -> None:
    with pytest.raises(PlannerError, match="turn_margin_m"):
        build_route(RECT, RouteConfig(turn_margin_m=10.0))


def test_auto_angle_picks_fewest_turns() -> None:
    tall = Field(Polygon([(0, 0), (90, 0), (90, 150), (0, 150)]))
    assert auto_pass_angle(tall, 30.0) == pytest.approx(math.pi / 2)
    assert count_passes(tall, math.pi / 2, 30.0) == 3
    assert count_passes(tall, 0.0, 30.0) == 5
    rotated = Field(Polygon([(0, 0), (150 * math.cos(0.5), 150 * math.sin(0.5)),
                             (150 * math.cos(0.5) - 90 * math.sin(0.5), 150 * math.sin(0.5) + 90 * math.cos(0.5)),
                             (-90 * math.sin(0.5), 90 * math.cos(0.5))]))
    route = build_route(rotated, RouteConfig())
    assert route.pass_angle_rad == pytest.approx(0.5)
    assert route.n_passes == 3


def test_fixed_pass_angle_is_used() -> None:
    route = build_route(RECT, RouteConfig(pass_angle_rad=math.pi / 2))
    assert route.n_passes == 5
    for a, b in _passes(route):
        assert a[0] == pytest.approx(b[0])
        assert {round(float(a[1]), 6), round(float(b[1]), 6)} == {0.0, 90.0}


def test_passes_are_clipped_to_a_trapezoid_strip_by_strip() -> None:
    trap = Field(Polygon([(0, 0), (150, 0), (120, 90), (30, 90)]))
    route = build_route(trap, RouteConfig(pass_angle_rad=0.0, turn_margin_m=30.0))
    passes = _passes(route)
    # Strip 0 (y in [0, 30]) spans the bottom edge, x in [0, 150].
    assert sorted([float(passes[0][0][0]), float(passes[0][1][0])]) == pytest.approx([0.0, 150.0])
    # Strip 2 (y in [60, 90]) spans x in [20, 130] (its widest row, y = 60).
    assert sorted([float(passes[2][0][0]), float(passes[2][1][0])]) == pytest.approx([20.0, 130.0])


def test_uneven_width_centres_the_passes() -> None:
    f = Field(Polygon([(0, 0), (150, 0), (150, 100), (0, 100)]))
    route = build_route(f, RouteConfig())
    ys = [float(a[1]) for a, _ in _passes(route)]
    assert ys == pytest.approx([5.0, 35.0, 65.0, 95.0])


@pytest.mark.parametrize("kwargs", [{"n_drones": 0}, {"spray_radius_m": -1.0}, {"turn_margin_m": math.nan},
                                    {"pass_angle_rad": math.inf}, {"turn_step_rad": 1.0}, {"n_drones": True}])
def test_route_config_rejects_bad_values(kwargs: dict[str, object]) -> None:
    with pytest.raises(PlannerConfigError):
        RouteConfig(**kwargs)

"""plan_leader: the obstacle contract, the bad inputs, and properties over random fields."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon

from agri_common.errors import FieldError
from agri_common.field import Field, Obstacle, load_field
from agri_common.trajectory import LEADER_ID
from agri_common.types import Phase
from agri_planner.errors import PlannerError
from agri_planner.planner import Method, PlannerConfig, keepout_entries, plan_leader
from agri_planner.route import RouteConfig, path_within

CONFIG = Path(__file__).resolve().parents[1] / "config"
RECT = Polygon([(0, 0), (150, 0), (150, 90), (0, 90)])


def _field(*obstacles: tuple[float, float, float], boundary: Polygon = RECT) -> Field:
    return Field(boundary, tuple(Obstacle(f"o{i}", (x, y), r) for i, (x, y, r) in enumerate(obstacles)),
                 source="test.yaml")


@pytest.mark.parametrize("method", list(Method))
def test_paper_simulation_field_plans_with_every_method(method: Method) -> None:
    fld = load_field(CONFIG / "paper_sim_field.yaml")
    plan = plan_leader(fld, PlannerConfig(method=method), plan_id=7)
    traj = plan.trajectory
    assert traj.drone_id == LEADER_ID
    assert traj.plan_id == 7
    assert plan.keepout_entries == 0
    assert plan.route.n_passes == 3
    np.testing.assert_allclose(traj.position_m[0], [0.0, 15.0, 5.0], atol=1e-9)
    assert set(np.unique(traj.phase)) == {Phase.SPRAY, Phase.TURN}
    np.testing.assert_array_equal(traj.spray, traj.phase == Phase.SPRAY)
    sprayed_x = traj.position_m[traj.spray, 0]
    step_m = 4.0 * traj.t_s[1] * 1.01 + 0.1  # one sample at cruise speed + one resampled point
    assert sprayed_x.min() == pytest.approx(0.0, abs=step_m)
    assert sprayed_x.max() == pytest.approx(150.0, abs=step_m)
    # Spray is on inside the field along x (to within a sample); the turns are outside it.
    inside = (traj.position_m[:, 0] >= -step_m) & (traj.position_m[:, 0] <= 150 + step_m)
    assert np.all(inside[traj.spray])
    assert not np.any(inside[(traj.phase == Phase.TURN) & (np.abs(traj.position_m[:, 0] - 75) < 74)])
    assert np.linalg.norm(traj.velocity_mps, axis=1).max() <= 4.0 + 1e-9
    assert np.linalg.norm(traj.acceleration_mps2, axis=1).max() <= 2.0 + 1e-9
    runout = RouteConfig().runout_m
    assert 3 * 150 < plan.path_length_m < 3 * 150 + 2 * (math.pi * 15 + 2 * runout) + 1


def test_obstacle_contract_keeps_only_the_leader_clear() -> None:
    """An obstacle on the middle pass: the leader goes round its keep-out and no
    further; a rigid follower abreast (world-frame offset) is not kept clear by the plan."""
    fld = _field((75.0, 45.0, 3.0))
    plan = plan_leader(fld, PlannerConfig())
    xy = plan.trajectory.position_m[:, :2]
    keepout = fld.keepout_radius_m(fld.obstacles[0])
    d_leader = np.hypot(xy[:, 0] - 75, xy[:, 1] - 45)
    assert plan.keepout_entries == 0
    assert d_leader.min() > keepout
    assert d_leader.min() < keepout + 1.0  # hugs the keep-out: not inflated by the formation's width
    middle = (np.abs(xy[:, 1] - 45) < 15) & plan.trajectory.spray
    assert np.abs(xy[middle, 1] - 45).max() < keepout + 1.0
    followers = [xy + np.array([0.0, dy]) for dy in (-12.0, -6.0, 6.0, 12.0)]
    d_followers = [np.hypot(f[:, 0] - 75, f[:, 1] - 45).min() for f in followers]
    assert min(d_followers) < keepout  # a rigid follower would enter: the formation stage's job


def test_obstacle_on_pass_classic_apf_stalls_improved_and_astar_go_round() -> None:
    fld = _field((75.0, 45.0, 3.0))
    with pytest.raises(PlannerError, match="unreachable with apf_classic"):
        plan_leader(fld, PlannerConfig(method=Method.APF_CLASSIC))
    for method in (Method.APF, Method.ASTAR):
        assert plan_leader(fld, PlannerConfig(method=method)).keepout_entries == 0


def test_start_inside_a_keepout_raises() -> None:
    with pytest.raises(PlannerError, match=r"test\.yaml: the start .* inside a keep-out"):
        plan_leader(_field((1.0, 15.0, 2.0)))


def test_unreachable_last_target_raises() -> None:
    with pytest.raises(PlannerError, match=r"test\.yaml: the last target .* unreachable"):
        plan_leader(_field((150.0, 75.0, 2.0)))


def test_turn_margin_too_small_raises_naming_the_file() -> None:
    with pytest.raises(PlannerError, match=r"test\.yaml: the turns go"):
        plan_leader(_field(), PlannerConfig(route=RouteConfig(turn_margin_m=5.0)))


def test_targets_inside_keepouts_are_skipped_and_the_rest_reached() -> None:
    fld = _field((150.0, 15.0, 2.0))  # on the end of the first pass
    plan = plan_leader(fld)
    assert plan.skipped_targets >= 1
    assert plan.keepout_entries == 0


def test_keepout_entries_count_each_crossing() -> None:
    fld = _field((50.0, 45.0, 3.0))  # keep-out radius 4 m
    x = np.linspace(0, 100, 1001)
    there = np.column_stack([x, np.full_like(x, 45.0)])
    back = np.column_stack([x[::-1], np.full_like(x, 47.0)])
    entries, clearance = keepout_entries(fld, there)
    assert entries == 1
    assert clearance == pytest.approx(-4.0)
    assert keepout_entries(fld, np.vstack([there, back]))[0] == 2
    assert keepout_entries(fld, there[500:])[0] == 1  # starting inside counts as an entry
    assert keepout_entries(fld, there + np.array([0.0, 10.0])) == (0, pytest.approx(6.0))
    assert keepout_entries(_field(), there) == (0, math.inf)


@st.composite
def random_fields(draw: st.DrawFn) -> Field:
    w, h = draw(st.floats(40, 150)), draw(st.floats(30, 100))
    skew = draw(st.floats(0, 0.3)) * w
    boundary = Polygon([(0, 0), (w, 0), (w - skew, h), (0, h)])
    obstacles = draw(st.lists(st.tuples(st.floats(0, 1), st.floats(0, 1), st.floats(0.5, 6.0)), max_size=5))
    return Field(boundary, tuple(Obstacle(f"o{i}", (fx * (w - skew), fy * h), r)
                                 for i, (fx, fy, r) in enumerate(obstacles)), source="random.yaml")


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
@given(st.data(), st.sampled_from([Method.APF, Method.APF, Method.ASTAR]), st.sampled_from([None, 0.0, 0.7]))
def test_random_fields_clear_inside_margin_and_every_target_or_raise(
    data: st.DataObject, method: Method, angle: float | None
) -> None:
    try:
        fld = data.draw(random_fields())
    except FieldError:
        return
    cfg = PlannerConfig(method=method, route=RouteConfig(pass_angle_rad=angle, turn_margin_m=25.0))
    try:
        plan = plan_leader(fld, cfg)
    except PlannerError:
        return  # raising is the other allowed outcome
    xy = plan.trajectory.position_m[:, :2]
    assert plan.keepout_entries == 0
    assert np.all(fld.clearance_m(xy) > 0)
    assert np.all(fld.clearance_m(plan.path_xy_m) > 0)
    assert path_within(fld, xy, cfg.route.turn_margin_m)
    # Every kept route target is on the geometric path (reached exactly), in order.
    idx = [int(np.argmin(np.hypot(*(plan.path_xy_m - t).T))) for t in plan.targets_xy_m]
    for t, i in zip(plan.targets_xy_m, idx, strict=True):
        assert np.hypot(*(plan.path_xy_m[i] - t)) < 1e-9
    assert idx == sorted(idx)

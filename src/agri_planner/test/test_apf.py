"""APF core: potentials and forces against closed forms and finite differences,
the loop force's defined degenerate behaviour, and the local-minimum traps."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_planner.apf import (
    ApfConfig,
    ApfMethod,
    ExitReason,
    attractive_force,
    attractive_potential,
    loop_force,
    plan_apf,
    repulsive_force,
    repulsive_potential,
)
from agri_planner.errors import ApfConfigError, PlannerError

CFG = ApfConfig()
OBS = np.array([[0.0, 0.0, 3.0]])


def _fd_gradient(fun, xy: np.ndarray, h: float = 1e-6) -> np.ndarray:
    g = np.zeros(2)
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        g[k] = (fun(xy + e) - fun(xy - e)) / (2 * h)
    return g


def test_config_defaults_are_table_1() -> None:
    assert (CFG.Rp_m, CFG.rho0_m, CFG.b, CFG.a1, CFG.a2, CFG.delta_m) == (15.0, 0.5, 2.5, 1.5, 2.5, 0.1)


@pytest.mark.parametrize(
    "kwargs",
    [{"rho0_m": 0.0}, {"b": -1.0}, {"delta_m": math.nan}, {"mu": -0.1}, {"loop_sense": 0}, {"a1": math.inf},
     {"goal_tolerance_m": 0.01}, {"max_iterations": 0}],
)
def test_config_rejects_nonphysical_values(kwargs: dict[str, float]) -> None:
    with pytest.raises(ApfConfigError):
        ApfConfig(**kwargs)


@given(st.floats(0.01, 0.49), st.floats(-math.pi, math.pi))
def test_repulsive_potential_closed_form(d: float, angle: float) -> None:
    xy = (3.0 + d) * np.array([math.cos(angle), math.sin(angle)])
    q = d / CFG.rho0_m
    expected = CFG.b * (q * q - 2 * math.log(q) - 1)
    assert float(repulsive_potential(xy, OBS, CFG)) == pytest.approx(expected, rel=1e-9)
    force = repulsive_force(xy, OBS, CFG)
    mag = 2 * CFG.b * (1 / d - d / CFG.rho0_m**2)
    np.testing.assert_allclose(force, mag * xy / np.linalg.norm(xy), rtol=1e-9)


def test_repulsive_zero_beyond_band_and_inf_inside() -> None:
    assert float(repulsive_potential(np.array([3.6, 0.0]), OBS, CFG)) == 0.0
    np.testing.assert_array_equal(repulsive_force(np.array([3.6, 0.0]), OBS, CFG), [0.0, 0.0])
    assert math.isinf(float(repulsive_potential(np.array([2.0, 0.0]), OBS, CFG)))
    # C1 at the band edge: value and slope vanish from the inside.
    assert float(repulsive_potential(np.array([3.4999999, 0.0]), OBS, CFG)) == pytest.approx(0.0, abs=1e-9)


@given(st.floats(0.02, 0.48), st.floats(-math.pi, math.pi))
def test_repulsive_force_is_negative_gradient(d: float, angle: float) -> None:
    xy = (3.0 + d) * np.array([math.cos(angle), math.sin(angle)])
    g = _fd_gradient(lambda p: float(repulsive_potential(p, OBS, CFG)), xy, h=1e-7)
    np.testing.assert_allclose(repulsive_force(xy, OBS, CFG), -g, rtol=1e-5, atol=1e-6)


@given(st.floats(-40, 40), st.floats(-40, 40))
def test_attractive_closed_form_and_gradient(x: float, y: float) -> None:
    target = np.array([1.0, -2.0])
    xy = np.array([x, y])
    dist = float(np.linalg.norm(xy - target))
    if abs(dist - CFG.Rp_m) < 1e-3:  # the gain switches at Rp: no gradient there
        return
    a = CFG.a1 if dist <= CFG.Rp_m else CFG.a2
    assert float(attractive_potential(xy, target, CFG)) == pytest.approx(a * dist**2)
    np.testing.assert_allclose(attractive_force(xy, target, CFG), -2 * a * (xy - target))
    g = _fd_gradient(lambda p: float(attractive_potential(p, target, CFG)), xy)
    np.testing.assert_allclose(attractive_force(xy, target, CFG), -g, rtol=1e-5, atol=1e-4)


def test_attraction_points_to_target_with_piecewise_gain() -> None:
    target = np.array([0.0, 0.0])
    near = attractive_force(np.array([10.0, 0.0]), target, CFG)
    far = attractive_force(np.array([20.0, 0.0]), target, CFG)
    np.testing.assert_allclose(near, [-2 * 1.5 * 10, 0.0])
    np.testing.assert_allclose(far, [-2 * 2.5 * 20, 0.0])


@given(st.floats(-10, 10), st.floats(-10, 10), st.floats(-10, 10), st.floats(-10, 10))
def test_loop_force_closed_form(ox: float, oy: float, tx: float, ty: float) -> None:
    f_po, f_pt = np.array([ox, oy]), np.array([tx, ty])
    f_p = f_po + f_pt
    c = np.cross(np.append(f_po, 0), np.append(f_pt, 0))
    direction3 = np.cross(c, np.append(f_p, 0))
    if np.linalg.norm(direction3) < 1e-3 or np.linalg.norm(f_pt) < 1e-3:
        return
    expected = CFG.mu * abs(f_p @ f_pt) / np.linalg.norm(f_pt) * direction3[:2] / np.linalg.norm(direction3)
    force, sense = loop_force(f_po, f_pt, CFG)
    np.testing.assert_allclose(force, expected, rtol=1e-9, atol=1e-9)
    assert sense == (1 if c[2] > 0 else -1)
    assert abs(force @ f_p) <= 1e-9 * (1 + np.linalg.norm(f_p) * np.linalg.norm(force))


def test_loop_force_collinear_uses_configured_sense() -> None:
    f_pt = np.array([10.0, 0.0])
    f_po = np.array([-4.0, 0.0])
    force, sense = loop_force(f_po, f_pt, CFG)
    assert sense == CFG.loop_sense == 1
    np.testing.assert_allclose(force, [0.0, CFG.mu * 6.0])  # rot90(F_p) * mu |F_p.F_pt|/|F_pt|
    force_cw, sense_cw = loop_force(f_po, f_pt, ApfConfig(loop_sense=-1))
    assert sense_cw == -1
    np.testing.assert_allclose(force_cw, -force)


def test_loop_force_at_stagnation_has_floor_along_wall() -> None:
    f_pt = np.array([10.0, 0.0])
    force, _ = loop_force(-f_pt, f_pt, CFG, wall_normal=np.array([-1.0, 0.0]))
    np.testing.assert_allclose(force, [0.0, -CFG.loop_floor * 10.0])  # rot90 of the wall normal
    assert np.linalg.norm(force) > 0


def test_straight_line_without_obstacles_is_exact_fixed_step() -> None:
    res = plan_apf((0.0, 0.0), (10.05, 0.0), np.zeros((0, 3)))
    assert res.reached
    assert res.exit_reason is ExitReason.REACHED
    steps = np.linalg.norm(np.diff(res.path_xy_m, axis=0), axis=1)
    np.testing.assert_allclose(steps[:-1], 0.1)
    np.testing.assert_array_equal(res.path_xy_m[-1], [10.05, 0.0])


TRAPS = {  # name: (obstacles, goal); the start is the origin
    "one obstacle straight between": (np.array([[10.0, 0.0, 2.0]]), (20.0, 0.0)),
    "concave group of three": (np.array([[10.0, 0.0, 2.0], [9.0, 3.5, 2.0], [9.0, -3.5, 2.0]]), (20.0, 0.0)),
    # Nearly collinear, so the loop force first turns towards a dead-end corner where a
    # larger keep-out overlaps: the sense must reverse.
    "dead-end corner of two overlapping keep-outs": (
        np.array([[15.16, -0.38, 5.5], [7.98, 11.73, 8.59]]), (29.43, 0.0)),
}


@pytest.mark.parametrize("name", list(TRAPS))
def test_local_minimum_trap_classic_stalls_improved_reaches(name: str) -> None:
    obs, goal = TRAPS[name]
    classic = plan_apf((0.0, 0.0), goal, obs, method=ApfMethod.CLASSIC)
    improved = plan_apf((0.0, 0.0), goal, obs, method=ApfMethod.IMPROVED)
    assert not classic.reached
    assert classic.exit_reason is ExitReason.STALLED
    assert np.linalg.norm(classic.path_xy_m[-1] - goal) > 10.0
    assert improved.reached
    np.testing.assert_array_equal(improved.path_xy_m[-1], goal)
    for path in (classic.path_xy_m, improved.path_xy_m):
        clearance = np.hypot(path[:, None, 0] - obs[:, 0], path[:, None, 1] - obs[:, 1]) - obs[:, 2]
        assert clearance.min() > 0.0


def test_start_inside_keepout_raises() -> None:
    with pytest.raises(PlannerError, match="inside the keep-out"):
        plan_apf((10.5, 0.0), (20.0, 0.0), TRAPS["one obstacle straight between"][0])


def test_enclosed_target_is_not_reached() -> None:
    ring = np.array([[20 + 4 * math.cos(a), 4 * math.sin(a), 1.8] for a in np.linspace(0, 2 * math.pi, 9)[:-1]])
    res = plan_apf((0.0, 0.0), (20.0, 0.0), ring, ApfConfig(stall_window=500))
    assert not res.reached
    clearance = np.hypot(res.path_xy_m[:, None, 0] - ring[:, 0], res.path_xy_m[:, None, 1] - ring[:, 1]) - ring[:, 2]
    assert clearance.min() > 0.0


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.tuples(st.floats(3, 27), st.floats(-8, 8), st.floats(0.5, 3.0)), min_size=1, max_size=6),
    st.sampled_from(list(ApfMethod)),
)
def test_path_never_enters_a_keepout(obstacles: list[tuple[float, float, float]], method: ApfMethod) -> None:
    obs = np.array(obstacles)
    start, goal = np.array([0.0, 0.0]), np.array([30.0, 0.0])
    d_start = np.hypot(obs[:, 0] - start[0], obs[:, 1] - start[1]) - obs[:, 2]
    d_goal = np.hypot(obs[:, 0] - goal[0], obs[:, 1] - goal[1]) - obs[:, 2]
    if d_start.min() <= 0.6 or d_goal.min() <= 0.6:
        return
    res = plan_apf(start, goal, obs, ApfConfig(stall_window=800), method)
    path = res.path_xy_m
    clearance = np.hypot(path[:, None, 0] - obs[:, 0], path[:, None, 1] - obs[:, 1]) - obs[:, 2]
    assert clearance.min() > 0.0
    # Consecutive points are no further apart than one step, and each segment stays clear.
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    assert seg.max() <= CFG.delta_m + 1e-9
    assert res.reached == bool(np.linalg.norm(path[-1] - goal) == 0.0)

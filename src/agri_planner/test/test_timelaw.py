"""Time law: closed-form trapezoid on a line, curvature speed cap, bounds as properties."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_common.types import Phase
from agri_planner.errors import PlannerConfigError
from agri_planner.timelaw import TimeLawConfig, smooth_path, time_law

CFG = TimeLawConfig()


def _phases(n: int, phase: Phase = Phase.SPRAY) -> np.ndarray:
    return np.full(n - 1, int(phase), dtype=np.uint8)


def test_straight_line_is_a_trapezoid_in_closed_form() -> None:
    length = 100.0
    path = np.column_stack([np.linspace(0, length, 1001), np.zeros(1001)])
    traj, _ = time_law(path, _phases(1001), CFG)
    v, a = CFG.speed_mps, CFG.tangential_accel_mps2
    assert traj.duration_s == pytest.approx(length / v + v / a, rel=1e-3)
    speed = np.linalg.norm(traj.velocity_mps, axis=1)
    assert speed.max() == pytest.approx(v)
    np.testing.assert_allclose(traj.position_m[[0, -1]], [[0, 0, 5.0], [length, 0, 5.0]], atol=1e-9)
    assert speed[0] == 0.0
    assert speed[-1] == pytest.approx(0.0, abs=1e-6)
    np.testing.assert_allclose(traj.yaw_rad, 0.0, atol=1e-12)
    assert np.all(np.diff(traj.t_s) <= CFG.dt_s + 1e-12)
    np.testing.assert_allclose(np.diff(traj.t_s)[:-1], CFG.dt_s, atol=1e-9)


def test_circle_speed_respects_centripetal_limit() -> None:
    r = 4.0
    th = np.linspace(0, 2 * math.pi, 800)
    path = np.column_stack([r * np.cos(th), r * np.sin(th)])
    traj, sp = time_law(path, _phases(800, Phase.TURN), CFG)
    # Gaussian smoothing of a circle shrinks it to r exp(-sigma^2 / (2 r^2)).
    r_s = r * math.exp(-(CFG.smoothing_m**2) / (2 * r * r))
    mid = len(sp.curvature_1pm) // 2
    assert sp.curvature_1pm[mid] == pytest.approx(1 / r_s, rel=0.01)
    speed = np.linalg.norm(traj.velocity_mps, axis=1)
    middle = speed[len(speed) // 4 : 3 * len(speed) // 4]  # away from the reflected ends
    np.testing.assert_allclose(middle, math.sqrt(CFG.normal_accel_mps2 * r_s), rtol=0.01)
    assert np.linalg.norm(traj.acceleration_mps2, axis=1).max() <= CFG.accel_mps2 * (1 + 1e-9)
    assert not traj.spray.any()
    mid_slice = slice(len(speed) // 4, 3 * len(speed) // 4)
    np.testing.assert_allclose(traj.yaw_rate_radps[mid_slice], speed[mid_slice] / r_s, rtol=0.01)


def test_velocity_is_the_derivative_of_position() -> None:
    th = np.linspace(0, math.pi, 400)
    path = np.column_stack([20 * np.cos(th), 20 * np.sin(th)])
    traj, _ = time_law(path, _phases(400), CFG)
    fd = np.gradient(traj.position_m[:, :2], traj.t_s, axis=0)
    np.testing.assert_allclose(fd[5:-5], traj.velocity_mps[5:-5, :2], atol=0.02)
    fd_a = np.gradient(traj.velocity_mps[:, :2], traj.t_s, axis=0)
    inner = slice(50, -50)
    assert np.median(np.linalg.norm(fd_a[inner] - traj.acceleration_mps2[inner, :2], axis=1)) < 0.05


def test_smoothing_preserves_lines_and_ends() -> None:
    path = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    sp = smooth_path(path, _phases(3), CFG)
    np.testing.assert_allclose(sp.xy_m[0], [0, 0], atol=1e-12)
    np.testing.assert_allclose(sp.xy_m[-1], [10, 10], atol=1e-12)
    assert np.abs(sp.xy_m[:50, 1]).max() < 1e-9  # far from the corner the line is untouched


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.floats(-50, 50), st.floats(-50, 50)), min_size=2, max_size=8),
       st.floats(1.0, 6.0), st.floats(0.5, 3.0))
def test_bounds_hold_on_any_polyline(pts: list[tuple[float, float]], speed: float, accel: float) -> None:
    path = np.asarray(pts)
    if np.sum(np.hypot(*np.diff(path, axis=0).T)) < 1.0:
        return
    cfg = TimeLawConfig(speed_mps=speed, accel_mps2=accel)
    traj, _ = time_law(path, _phases(len(path)), cfg)
    assert np.linalg.norm(traj.velocity_mps, axis=1).max() <= speed + 1e-9
    assert np.linalg.norm(traj.acceleration_mps2, axis=1).max() <= accel * (1 + 1e-6)
    assert np.all(np.diff(traj.t_s) > 0)
    np.testing.assert_allclose(traj.position_m[0, :2], path[0], atol=1e-9)
    np.testing.assert_allclose(traj.position_m[-1, :2], path[-1], atol=1e-6)


@pytest.mark.parametrize("kwargs", [{"speed_mps": 0.0}, {"accel_mps2": -1.0}, {"dt_s": math.nan},
                                    {"smoothing_m": -0.1}, {"altitude_m": math.inf},
                                    {"turn_speed_mps": -1.0}, {"turn_speed_mps": math.nan},
                                    {"turn_cap_from_deg": -1.0}, {"turn_cap_from_deg": 90.0}])
def test_time_law_config_rejects_bad_values(kwargs: dict[str, float]) -> None:
    with pytest.raises(PlannerConfigError):
        TimeLawConfig(**kwargs)


def test_the_turn_speed_caps_only_the_turns() -> None:
    # a pass east, a 20 m turn leg north, a pass west: straight legs, so only the cap slows the turn
    path = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 20.0], [0.0, 20.0]])
    phase = np.array([int(Phase.SPRAY), int(Phase.TURN), int(Phase.SPRAY)], dtype=np.uint8)
    fast, _ = time_law(path, phase, TimeLawConfig(speed_mps=4.0, accel_mps2=2.0, smoothing_m=0.0))
    slow, _ = time_law(path, phase, TimeLawConfig(speed_mps=4.0, accel_mps2=2.0, smoothing_m=0.0, turn_speed_mps=1.5))
    speed = np.linalg.norm(slow.velocity_mps[:, :2], axis=1)
    assert speed[slow.phase == int(Phase.TURN)].max() <= 1.5 + 1e-9
    assert speed[slow.phase == int(Phase.SPRAY)].max() == pytest.approx(4.0)  # the passes keep the cruise
    dt = slow.t_s[1] - slow.t_s[0]
    turn_s = np.count_nonzero(slow.phase == int(Phase.TURN)) * dt
    assert 20.0 / 1.5 <= turn_s <= 20.0 / 1.5 + 1.5 / (2.0 / math.sqrt(2.0)) + 2 * dt  # cruise at the cap
    spray_s = [np.count_nonzero(t.phase == int(Phase.SPRAY)) * dt for t in (fast, slow)]
    assert spray_s[0] == pytest.approx(spray_s[1], abs=2 * dt)  # the passes, stopping at the corners, unchanged
    above, _ = time_law(path, phase, TimeLawConfig(speed_mps=4.0, accel_mps2=2.0, smoothing_m=0.0, turn_speed_mps=9.0))
    assert above.t_s[-1] == pytest.approx(fast.t_s[-1])  # a cap above the cruise changes nothing


def test_the_turn_cap_can_spare_the_turn_legs_that_head_near_the_passes() -> None:
    # a pass east, a turn leg at 30 deg from it, one at 90 deg, a pass west
    path = np.array([[0.0, 0.0], [100.0, 0.0], [117.32, 10.0], [117.32, 30.0], [0.0, 30.0]])
    phase = np.array([int(Phase.SPRAY), int(Phase.TURN), int(Phase.TURN), int(Phase.SPRAY)], dtype=np.uint8)
    law = TimeLawConfig(speed_mps=4.0, accel_mps2=2.0, smoothing_m=0.0, turn_speed_mps=1.5, turn_cap_from_deg=48.0)
    traj, _ = time_law(path, phase, law)
    speed = np.linalg.norm(traj.velocity_mps[:, :2], axis=1)
    xy = traj.position_m[:, :2]
    diagonal = (traj.phase == int(Phase.TURN)) & (xy[:, 1] > 3.0) & (xy[:, 1] < 7.0)  # mid 30-degree leg
    north = (traj.phase == int(Phase.TURN)) & (xy[:, 1] > 12.0)  # the 90-degree leg
    assert speed[diagonal].max() > 3.0  # spared: its neighbours' lines are 6 cos 30 m apart
    assert speed[north].max() <= 1.5 + 1e-9

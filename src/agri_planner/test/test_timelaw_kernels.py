"""The compiled time law (timelaw_kernels via timelaw) against the numpy law (timelaw_numpy).

The kernels are loops over the same arithmetic, except that the Gaussian smoothing sums in
another order and skips the points whose window lies on one straight run (where a symmetric
kernel returns the point itself); so the two agree to rounding, held here at 1e-9 m
(positions), on the paper fields and on random polylines with straight runs, corners,
repeated points and reversals.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from agri_common.field import load_field
from agri_common.types import Phase
from agri_planner.errors import PlannerError
from agri_planner.planner import Method, PlannerConfig, plan_leader
from agri_planner.timelaw import TimeLawConfig, smooth_path, speed_profile, time_law
from agri_planner.timelaw_numpy import smooth_path_numpy, speed_profile_numpy, time_law_numpy

CONFIG = Path(__file__).resolve().parents[1] / "config"
ATOL_M = 1e-9


def _assert_same_law(path: np.ndarray, phase: np.ndarray, cfg: TimeLawConfig) -> None:
    sp, ref = smooth_path(path, phase, cfg), smooth_path_numpy(path, phase, cfg)
    np.testing.assert_allclose(sp.xy_m, ref.xy_m, rtol=0, atol=ATOL_M)
    np.testing.assert_allclose(sp.s_m, ref.s_m, rtol=0, atol=ATOL_M)
    np.testing.assert_allclose(sp.tangent, ref.tangent, rtol=0, atol=1e-7)
    np.testing.assert_array_equal(sp.phase, ref.phase)
    # Curvature is a second difference of the smoothed points: rounding there is amplified
    # by 1 / ds^2, so it is compared relative to its own scale.
    scale = max(1.0, float(np.max(np.abs(ref.curvature_1pm))))
    np.testing.assert_allclose(sp.curvature_1pm, ref.curvature_1pm, rtol=0, atol=1e-6 * scale)
    np.testing.assert_allclose(speed_profile(ref, cfg), speed_profile_numpy(ref, cfg), rtol=0, atol=1e-12)
    traj, _ = time_law(path, phase, cfg)
    want, _ = time_law_numpy(path, phase, cfg)
    assert traj.n == want.n
    np.testing.assert_allclose(traj.t_s, want.t_s, rtol=0, atol=1e-9)
    np.testing.assert_allclose(traj.position_m, want.position_m, rtol=0, atol=ATOL_M)
    np.testing.assert_allclose(traj.velocity_mps, want.velocity_mps, rtol=0, atol=1e-7)
    np.testing.assert_allclose(traj.yaw_rad, want.yaw_rad, rtol=0, atol=1e-7)
    np.testing.assert_array_equal(traj.phase, want.phase)
    np.testing.assert_array_equal(traj.spray, want.spray)


@pytest.mark.parametrize("name", ["paper_sim_field.yaml", "paper_field_test.yaml"])
@pytest.mark.parametrize("method", [Method.APF, Method.ASTAR])
def test_kernels_match_the_numpy_law_on_the_paper_fields(name: str, method: Method) -> None:
    plan = plan_leader(load_field(CONFIG / name), PlannerConfig(method=method))
    n = len(plan.path_xy_m) - 1
    phase = np.where(np.arange(n) % 700 < 400, int(Phase.SPRAY), int(Phase.TURN)).astype(np.uint8)
    _assert_same_law(plan.path_xy_m, phase, PlannerConfig().time_law)


def _polyline(draw_pts: list[tuple[float, float]], repeats: list[int]) -> np.ndarray:
    """Corners from ``draw_pts``, each leg cut into ``repeats`` collinear pieces (straight
    runs of many segments, as the APF's fixed steps make)."""
    out = [np.asarray(draw_pts[0], dtype=np.float64)]
    for k in range(1, len(draw_pts)):
        a, b = np.asarray(draw_pts[k - 1]), np.asarray(draw_pts[k])
        m = repeats[(k - 1) % len(repeats)]
        out.extend(a + (b - a) * (j / m) for j in range(1, m + 1))
    return np.asarray(out)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.tuples(st.floats(-60, 60), st.floats(-60, 60)), min_size=2, max_size=8),
    st.lists(st.integers(1, 120), min_size=1, max_size=4),
    st.floats(1.0, 6.0), st.floats(0.5, 3.0), st.sampled_from([0.01, 0.02, 0.05]),
    st.sampled_from([0.0, 0.3, 1.0, 2.5]), st.sampled_from([0.0, 0.5, 2.0]),
)
def test_kernels_match_the_numpy_law_on_any_polyline(  # noqa: PLR0917 - hypothesis arguments
    corners: list[tuple[float, float]], repeats: list[int], speed: float, accel: float, dt: float, sigma: float,
    turn_speed: float,
) -> None:
    path = _polyline(corners, repeats)
    if np.sum(np.hypot(*np.diff(path, axis=0).T)) < 1.0:
        return
    legs = np.diff(np.asarray(corners), axis=0)
    legs = legs[np.hypot(legs[:, 0], legs[:, 1]) > 1e-12]
    cos = np.sum(legs[1:] * legs[:-1], axis=1) / np.maximum(
        np.hypot(legs[1:, 0], legs[1:, 1]) * np.hypot(legs[:-1, 0], legs[:-1, 1]), 1e-300)
    # At an exact reversal the smoothed path stops dead at the cusp, where the tangent is
    # 0 / 0: numpy's symmetric sums give 0, the kernel's rounding a unit vector.
    assume(bool(np.all(cos > -0.999)))
    phase = np.where(np.arange(len(path) - 1) % 7 < 4, int(Phase.SPRAY), int(Phase.TURN)).astype(np.uint8)
    _assert_same_law(path, phase, TimeLawConfig(speed_mps=speed, accel_mps2=accel, dt_s=dt, smoothing_m=sigma,
                                                turn_speed_mps=turn_speed))


def test_repeated_points_are_dropped_like_the_numpy_law() -> None:
    path = np.array([[0.0, 0.0], [0.0, 0.0], [10.0, 0.0], [10.0, 0.0], [10.0, 8.0], [10.0, 8.0]])
    phase = np.array([1, 1, 2, 2, 1], dtype=np.uint8)
    _assert_same_law(path, phase, TimeLawConfig())


def test_a_straight_run_is_left_unsmoothed_and_a_corner_is_rounded() -> None:
    path = _polyline([(0.0, 0.0), (30.0, 0.0), (30.0, 30.0)], [300])
    sp = smooth_path(path, np.ones(len(path) - 1, dtype=np.uint8), TimeLawConfig())
    far = np.abs(sp.xy_m[:, 0] - 30.0) + np.abs(sp.xy_m[:, 1]) > 4.0  # more than 3 sigma from the corner
    on_first_leg = far & (sp.xy_m[:, 0] < 26.0)
    assert np.all(sp.xy_m[on_first_leg, 1] == 0.0)
    corner = np.argmin(np.hypot(sp.xy_m[:, 0] - 30.0, sp.xy_m[:, 1]))
    assert np.hypot(sp.xy_m[corner, 0] - 30.0, sp.xy_m[corner, 1]) > 0.1  # the corner is cut


@pytest.mark.parametrize("bad", [np.zeros((1, 2)), np.zeros((3, 3)), np.zeros((4, 2))])
def test_bad_paths_raise_like_the_numpy_law(bad: np.ndarray) -> None:
    phase = np.ones(max(len(bad) - 1, 0), dtype=np.uint8)
    for law in (time_law, time_law_numpy):
        with pytest.raises(PlannerError):
            law(bad, phase, TimeLawConfig())

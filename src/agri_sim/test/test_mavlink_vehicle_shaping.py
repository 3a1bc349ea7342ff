"""Kinematic input shaping and the ArduCopter parameters behind the simulated copter's gains."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_sim.errors import SimConfigError
from agri_sim.mavlink_vehicle_config import SPRAYER_TUNE, CopterParams, parse_parm_file
from agri_sim.mavlink_vehicle_control import InnerLoopGains
from agri_sim.mavlink_vehicle_shaping import HorizontalShaper, limit_accel_braking_first, sqrt_controller

DT = 0.01


def _follow(shaper: HorizontalShaper, accel_of_t, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Shape a target that starts at rest at the origin and accelerates as ``accel_of_t``."""
    shaper.reset(np.zeros(3), np.zeros(3))
    p, v = np.zeros(2), np.zeros(2)
    dev, acc = [], []
    for k in range(steps):
        a = np.asarray(accel_of_t(k * DT), dtype=np.float64)
        pd, _vd, ad = shaper.step(p, v, a, DT)
        dev.append(np.linalg.norm(pd - p))
        acc.append(ad)
        p, v = p + v * DT + 0.5 * a * DT * DT, v + a * DT
    return np.array(dev), np.array(acc)


@given(st.floats(-4.0, 4.0), st.floats(-4.0, 4.0), st.floats(1.0, 20.0), st.floats(0.5, 3.0))
@settings(max_examples=40, deadline=None)
def test_the_desired_acceleration_never_jumps_faster_than_the_jerk_limit(ax: float, ay: float, jerk: float,
                                                                          t_step: float) -> None:
    shaper = HorizontalShaper(vel_max_mps=7.0, accel_max_mps2=4.0, jerk_max_mps3=jerk)
    _dev, acc = _follow(shaper, lambda t: (ax, ay) if t < t_step else (0.0, 0.0), 500)
    steps = np.linalg.norm(np.diff(acc, axis=0), axis=1)
    assert float(steps.max()) <= jerk * DT + 1e-9


def test_a_trapezoid_corner_costs_less_with_a_higher_jerk_limit_and_is_then_caught_up() -> None:
    def trapezoid(t: float) -> tuple[float, float]:
        return (2.0, 0.0) if t < 3.0 else (0.0, 0.0)

    worst = {}
    for jerk in (5.0, 20.0):
        dev, _acc = _follow(HorizontalShaper(5.0, 2.5, jerk), trapezoid, 800)
        worst[jerk] = float(dev.max())
        assert dev[-1] < 0.01  # back on the target at constant speed
    assert worst[20.0] < 0.25 * worst[5.0]


def test_sqrt_controller_is_linear_near_zero_and_braking_limited_far_away() -> None:
    assert sqrt_controller(0.1, 2.0, 2.5, 0.0) == pytest.approx(0.2)
    far = sqrt_controller(20.0, 2.0, 2.5, 0.0)
    assert far == pytest.approx(math.sqrt(2.0 * 2.5 * (20.0 - 2.5 / 8.0)))
    assert sqrt_controller(-20.0, 2.0, 2.5, 0.0) == pytest.approx(-far)
    assert sqrt_controller(0.001, 100.0, 0.0, 0.01) == pytest.approx(0.1)  # never overshoots in one step


@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(-20, 20), st.floats(-20, 20))
@settings(max_examples=60, deadline=None)
def test_limited_acceleration_keeps_the_limit_and_brakes_first(vx: float, vy: float, ax: float, ay: float) -> None:
    out = limit_accel_braking_first(np.array([vx, vy]), np.array([ax, ay]), 2.5)
    assert float(np.linalg.norm(out)) <= 2.5 + 1e-9
    speed = math.hypot(vx, vy)
    if speed > 1e-3:
        u = np.array([vx, vy]) / speed
        a_in = np.array([ax, ay])
        a_in = a_in * min(1.0, 5.0 / max(float(np.linalg.norm(a_in)), 1e-12))  # pre-limited to twice the limit
        along_in = float(a_in @ u)
        if along_in < 0.0:  # braking kept first: as much of it as the limit allows
            assert float(out @ u) == pytest.approx(max(along_in, -2.5), abs=1e-6)


def test_gains_from_the_default_parameters_are_arducopters() -> None:
    g = InnerLoopGains.from_params(CopterParams())
    assert (g.kp_pos_per_s, g.kp_vel_per_s, g.ki_vel_per_s2, g.kd_vel_s) == (1.0, 2.0, 1.0, 0.5)
    assert (g.max_speed_xy_mps, g.max_accel_xy_mps2, g.jerk_xy_mps3, g.i_max_mps2) == (5.0, 2.5, 5.0, 10.0)
    assert g.max_tilt_rad == pytest.approx(math.radians(30.0))


def test_the_attitude_accel_limit_caps_the_shaping_jerk() -> None:
    tuned = InnerLoopGains.from_params(CopterParams(**SPRAYER_TUNE))
    expected = 0.5 * math.sqrt(4.0 * math.radians(1800.0) * 9.80665)
    assert tuned.jerk_xy_mps3 == pytest.approx(expected, rel=1e-3)
    assert tuned.jerk_xy_mps3 < SPRAYER_TUNE["PSC_JERK_XY"]
    assert (tuned.max_speed_xy_mps, tuned.max_accel_xy_mps2) == (7.0, 4.0)


def test_parm_file_is_read_and_bad_lines_name_file_and_line(tmp_path: Path) -> None:
    good = tmp_path / "sprayer.parm"
    good.write_text("# tuning\nPSC_POSXY_P 2.0\nWPNAV_SPEED,700\n\n", encoding="utf-8")
    assert parse_parm_file(str(good)) == {"PSC_POSXY_P": 2.0, "WPNAV_SPEED": 700.0}
    bad = tmp_path / "bad.parm"
    for text, match in (("NOPE 1\n", "bad.parm:1: unknown parameter 'NOPE'"),
                        ("PSC_POSXY_P\n", "bad.parm:1: expected"), ("X 1\nPSC_VELXY_P fast\n", "bad.parm:1")):
        bad.write_text(text, encoding="utf-8")
        with pytest.raises(SimConfigError, match=match):
            parse_parm_file(str(bad))
    with pytest.raises(SimConfigError, match="cannot read"):
        parse_parm_file(str(tmp_path / "missing.parm"))

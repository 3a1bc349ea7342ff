"""Properties of the shared kernels: Euler-rate matrices, set-point extraction, switching."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_common.types import GRAVITY_MPS2
from agri_smc_controller.kernels import (
    differentiate_setpoint,
    euler_rate_matrix,
    euler_rate_matrix_dot,
    euler_rate_matrix_inv,
    switch,
    thrust_and_attitude,
)

angle = st.floats(-1.3, 1.3)
TILT = math.radians(35.0)


def body_z(att: np.ndarray) -> np.ndarray:
    r, p, y = att
    return np.array([math.cos(y) * math.sin(p) * math.cos(r) + math.sin(y) * math.sin(r),
                     math.sin(y) * math.sin(p) * math.cos(r) - math.cos(y) * math.sin(r),
                     math.cos(p) * math.cos(r)])


@settings(deadline=None)
@given(angle, angle)
def test_w_times_w_inverse_is_identity(phi: float, theta: float) -> None:
    w = euler_rate_matrix(phi, theta, 1e-3)
    assert np.allclose(w @ euler_rate_matrix_inv(phi, theta), np.eye(3), atol=1e-9)


def test_w_is_guarded_at_pitch_90_deg() -> None:
    w = euler_rate_matrix(0.3, math.pi / 2, 0.05)
    assert np.all(np.isfinite(w))
    assert np.abs(w).max() <= 1.0 / 0.05 + 1e-9


@settings(deadline=None)
@given(angle, angle, st.floats(-2, 2), st.floats(-2, 2))
def test_w_dot_is_the_time_derivative_of_w(phi: float, theta: float, phid: float, thetad: float) -> None:
    h = 1e-6
    numeric = (euler_rate_matrix(phi + h * phid, theta + h * thetad, 1e-3)
               - euler_rate_matrix(phi - h * phid, theta - h * thetad, 1e-3)) / (2 * h)
    assert np.allclose(euler_rate_matrix_dot(phi, theta, phid, thetad, 1e-3), numeric, rtol=1e-4, atol=1e-4)


vec = st.tuples(st.floats(-30, 30), st.floats(-30, 30), st.floats(-15, 30))


@settings(max_examples=300, deadline=None)
@given(vec, st.floats(-math.pi, math.pi), st.floats(20.0, 40.0))
def test_setpoints_respect_tilt_and_thrust_limits(a: tuple[float, float, float], yaw: float, mass: float) -> None:
    out = np.empty(7)
    thrust_and_attitude(np.array(a), yaw, mass, 800.0, 0.0, TILT, 0.5, out)
    tilt = math.acos(math.cos(out[4]) * math.cos(out[5]))
    assert tilt <= TILT + 1e-9
    assert 0.0 <= out[3] <= 800.0 + 1e-9
    assert math.isclose(np.linalg.norm(out[0:3]), out[3], rel_tol=1e-9)
    # the body +z axis of the set-point points along the (limited) thrust vector
    assert np.allclose(body_z(out[4:7]) * out[3], out[0:3], atol=1e-6 * max(out[3], 1.0))


@settings(deadline=None)
@given(st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(-3, 3)), st.floats(-math.pi, math.pi))
def test_setpoints_unlimited_give_m_times_a(a: tuple[float, float, float], yaw: float) -> None:
    acc = np.array(a) + np.array([0.0, 0.0, GRAVITY_MPS2])
    out = np.empty(7)
    thrust_and_attitude(acc, yaw, 30.0, 800.0, 0.0, TILT, 0.5, out)
    assert np.allclose(out[0:3], 30.0 * acc, atol=1e-9)
    assert math.isclose(out[6], math.atan2(math.sin(yaw), math.cos(yaw)))


@settings(deadline=None)
@given(st.floats(-10, 10), st.floats(0.01, 2.0))
def test_switching_functions(s: float, phi: float) -> None:
    sat = switch(s, phi, True)
    assert -1.0 <= sat <= 1.0
    if abs(s) >= phi:
        assert sat == math.copysign(1.0, s)
    else:
        assert math.isclose(sat, s / phi)
    assert switch(s, phi, False) == (0.0 if s == 0 else math.copysign(1.0, s))


def test_differencing_recovers_the_derivatives_of_a_quadratic() -> None:
    mem = np.zeros(8)
    d1, d2 = np.empty(3), np.empty(3)
    dt = 0.01
    for k in range(5):
        t = k * dt
        differentiate_setpoint(np.array([0.1 * t * t, 0.3 * t, 0.0]), t, mem, dt, 0.0, d1, d2)
    assert np.allclose(d1, [0.2 * (4 * dt) - 0.1 * dt, 0.3, 0.0], atol=1e-9)
    assert np.allclose(d2, [0.2, 0.0, 0.0], atol=1e-6)

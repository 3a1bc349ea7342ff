"""The §3 laws against their Lyapunov inequalities, on tiny local models of one law each.

Translational: the point mass p_ddot = a_d - G + d with |d_i| <= D_v (the thrust
vector applied exactly). Attitude: Theta_ddot = W_dot omega + W omega_dot with
omega_dot = J^-1 (-omega x J omega + tau). With sgn and the paper's law (the
smooth saturation switched off by a large approach speed) V_dot must satisfy
V_dot <= -c |e|^2 - k |S|^2 - eta |S|_1 + |e^T e'| eps / (|S|^2 + eps),
the last term being what the eps regularisation of (S^T)^-1 leaves.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_common.types import GRAVITY_MPS2
from agri_smc_controller.kernels import euler_rate_matrix, euler_rate_matrix_dot, wrap_angle
from agri_smc_controller.smc_laws import attitude_law, translational_law

C1, K1, K2, ETA1, DV, EPS = 8.0, 6.0, 10.0, 0.05, 0.3, 1e-2
C2, K3, K4, ETA2 = 9.0, 5.0, 12.0, 0.1
v3 = st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)).map(np.array)
unit3 = st.tuples(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0)).map(np.array)


@settings(max_examples=300, deadline=None)
@given(v3, v3, v3, unit3, st.booleans())
def test_translational_law_makes_v1_decrease(e1: np.ndarray, e1_dot: np.ndarray, acc_ref: np.ndarray,
                                             d_unit: np.ndarray, use_sat: bool) -> None:
    a_d, s1, info = np.empty(3), np.empty(3), np.empty(5)
    translational_law(e1, e1_dot, acc_ref, C1, K1, K2, ETA1, DV, 0.2, use_sat, EPS, 1e9, a_d, s1, info)
    d = DV * d_unit
    e1_ddot = a_d - np.array([0.0, 0.0, GRAVITY_MPS2]) - acc_ref + d
    lam = K1 + C1
    assert np.allclose(s1, lam * e1 + e1_dot)
    s1_dot = lam * e1_dot + e1_ddot
    v1_dot = e1 @ e1_dot + s1 @ s1_dot
    e2 = s1 - K1 * e1
    ss = s1 @ s1
    bound = -C1 * (e1 @ e1) - K2 * ss + abs(e1 @ e2) * EPS / (ss + EPS) + 1e-9
    if not use_sat:  # sgn: the reaching term dominates the bounded disturbance
        bound -= ETA1 * np.abs(s1).sum()
    else:  # sat: inside the boundary layer the switching term is linear, the disturbance may win there
        bound += DV * np.abs(s1).sum()
    assert v1_dot <= bound


def test_translational_law_is_gravity_plus_feedforward_on_the_path() -> None:
    a_d, s1, info = np.empty(3), np.empty(3), np.empty(5)
    v1 = translational_law(np.zeros(3), np.zeros(3), np.array([1.0, -2.0, 0.5]), C1, K1, K2, ETA1, DV, 0.2, True,
                           EPS, 0.5, a_d, s1, info)
    assert v1 == 0.0
    assert np.allclose(s1, 0.0)
    assert np.allclose(a_d, [1.0, -2.0, 0.5 + GRAVITY_MPS2])


@settings(deadline=None)
@given(st.floats(0.05, 20.0))
def test_far_from_the_path_the_approach_speed_is_bounded(offset_m: float) -> None:
    a_d, s1, info = np.empty(3), np.empty(3), np.empty(5)
    translational_law(np.array([offset_m, 0.0, 0.0]), np.zeros(3), np.zeros(3), C1, K1, K2, ETA1, DV, 0.2, True,
                      EPS, 0.5, a_d, s1, info)
    # sliding on S1 = 0 means e1_dot = -sigma(lam e1): speed <= approach_speed
    assert 0.0 < s1[0] <= 0.5 + 1e-12


att3 = st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(-3.0, 3.0)).map(np.array)
rate3 = st.tuples(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0), st.floats(-2.0, 2.0)).map(np.array)


@settings(max_examples=300, deadline=None)
@given(att3, rate3, att3, rate3, rate3, st.booleans())
def test_attitude_law_makes_v2_decrease(  # noqa: PLR0917 - hypothesis draws
        att: np.ndarray, rate: np.ndarray, att_d: np.ndarray, att_d_dot: np.ndarray,
                                        att_d_ddot: np.ndarray, use_sat: bool) -> None:
    inertia = np.array([2.2, 2.2, 3.6])
    tau = np.empty(3)
    attitude_law(att, rate, att_d, att_d_dot, att_d_ddot, inertia, C2, K3, K4, ETA2, 0.0, 0.5, use_sat, EPS, 1e-3,
                 tau)
    w = euler_rate_matrix(att[0], att[1], 1e-3)
    eul_dot = w @ rate
    w_dot = euler_rate_matrix_dot(att[0], att[1], eul_dot[0], eul_dot[1], 1e-3)
    omega_dot = (-np.cross(rate, inertia * rate) + tau) / inertia
    eul_ddot = w_dot @ rate + w @ omega_dot
    e3 = np.array([wrap_angle(a - b) for a, b in zip(att, att_d, strict=True)])
    e3_dot = eul_dot - att_d_dot
    lam = K3 + C2
    s2 = lam * e3 + e3_dot
    v2_dot = e3 @ e3_dot + s2 @ (lam * e3_dot + eul_ddot - att_d_ddot)
    e4 = s2 - K3 * e3
    ss = s2 @ s2
    bound = -C2 * (e3 @ e3) - K4 * ss + abs(e3 @ e4) * EPS / (ss + EPS) + 1e-7
    if not use_sat:
        bound -= ETA2 * np.abs(s2).sum()
    assert v2_dot <= bound

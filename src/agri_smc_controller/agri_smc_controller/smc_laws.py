"""The paper's §3 sliding-mode laws, read as in ``shared/paper/NOTES.md`` (numba kernels).

Translational loop (ENU, m, s):
    e1 = p - p_d,  e2 = v + c1 e1 - v_d,  S1 = k1 e1 + e2 = (k1 + c1) e1 + e1_dot
    a_d = G - (k1 + c1) e1_dot + p_d_ddot - k2 S1 - (eta1 + D_v) sw(S1)
          - S1 (e1^T e2) / (|S1|^2 + eps)
The bracket is the desired specific thrust a_d (h has no inverse): thrust
m |a_d| along a_d, roll/pitch extracted from its direction given the path yaw
(:func:`agri_smc_controller.kernels.thrust_and_attitude`).

Attitude loop (ZYX Euler angles Theta, FLU body rates omega):
    e3 = Theta - Theta_d,  e4 = W omega + c2 e3 - Theta_d_dot,  S2 = k3 e3 + e4
    W Gamma = -W f - W_dot omega - (k3 + c2) e3_dot + Theta_d_ddot - k4 S2
              - eta2 sw(S2) - S2 (e3^T e4) / (|S2|^2 + eps) - W D_omega sw(S2)
with f = -J^-1 (omega x J omega) and the applied torque J Gamma, clipped to the
moment limits. Departures from the printed law, both exact or inactive near the
path: the position term (k1 + c1) e1 of S1 passes through a smooth saturation of
level ``approach_speed_mps`` (see :func:`translational_law`; with Table 1's gains a
5 cm error already asks for the full 35 deg tilt, and outside that linear region
the printed law limit-cycles); and the ``W_dot omega`` term, which the
paper drops from Theta_ddot = W_dot omega + W omega_dot, is kept (it is exact and
cheap). sw is sgn or the boundary-layer sat(S / Phi), chosen by a parameter.

With these laws V1 = (|e1|^2 + |S1|^2) / 2 and V2 = (|e3|^2 + |S2|^2) / 2 satisfy
V_dot <= -c |e|^2 - k |S|^2 - eta |S| (up to the eps regularisation) when the
disturbance is within its bound.
"""

# ruff: noqa: PLR0917  (numba kernels take positional arguments only)

from __future__ import annotations

import math

import numpy as np

from agri_common.jit import jit
from agri_common.types import GRAVITY_MPS2, FloatArray
from agri_smc_controller.kernels import (
    clip_moment,
    differentiate_setpoint,
    euler_rate_matrix,
    euler_rate_matrix_dot,
    switch,
    thrust_and_attitude,
    wrap_angle,
)

# Layout of the packed parameter vector (built once by smc.pack_smc_params).
P_C1, P_K1, P_K2, P_ETA1, P_DV = 0, 1, 2, 3, 4
P_C2, P_K3, P_K4, P_ETA2, P_DW = 5, 6, 7, 8, 9
P_PHI1, P_PHI2, P_USE_SAT, P_EPS = 10, 11, 12, 13
P_MAX_THRUST, P_MIN_THRUST, P_MAX_TILT, P_MIN_COS, P_MIN_AZ = 14, 15, 16, 17, 18
P_MAX_MOMENT = 19  # 19, 20, 21
P_DT, P_FILTER, P_VMAX, P_MODEL_FF, P_REF_FILTER, P_DIST_FILTER = 22, 23, 24, 25, 26, 27
N_PARAMS = 28

# Layout of the output vector of smc_update.
O_THRUST, O_COLLECTIVE, O_ATT_SP, O_MOMENT, O_V1, O_V2 = 0, 3, 4, 7, 10, 11
N_OUT = 12

# Layout of the memory vector: [0:8] set-point differencing (kernels.differentiate_setpoint),
# then the last two collective thrusts, the filtered reference acceleration, time, call count.
# then the last velocity (3), the last model acceleration (3) and the disturbance estimate (3).
M_THRUST, M_THRUST_PREV, M_ACC, M_T, M_COUNT = 8, 9, 10, 13, 14
M_VEL, M_AMODEL, M_DHAT = 15, 18, 21
MEM_SIZE = 24


@jit
def translational_law(e1: FloatArray, e1_dot: FloatArray, acc_ref: FloatArray, c1: float, k1: float, k2: float,
                      eta1: float, d_v: float, phi1: float, use_sat: bool, eps: float, v_max: float,
                      a_d: FloatArray, s1: FloatArray, sig_info: FloatArray) -> float:
    """Desired specific thrust a_d (m/s^2, gravity included) and S1; returns V1.

    The position term lambda e1 (lambda = k1 + c1) of S1 goes through the smooth
    saturation sigma(u) = v_max tanh(|u| / v_max) u / |u|, and its time derivative
    J_sigma lambda e1_dot replaces lambda e1_dot in the bracket, so that S1_dot =
    -k2 S1 - ... holds exactly. For |lambda e1| << v_max, sigma(u) = u and this is
    the printed law; far from the path it bounds the approach speed by v_max.
    ``sig_info`` receives (u_x, u_y, u_z, g/|u|, g') for :func:`sigma_jacobian`.
    """
    lam = k1 + c1
    ux, uy, uz = lam * e1[0], lam * e1[1], lam * e1[2]
    n = math.sqrt(ux * ux + uy * uy + uz * uz)
    if n > 1e-12:
        th = math.tanh(n / v_max)
        g_over_n = v_max * th / n
        dg = 1.0 - th * th
    else:
        g_over_n = 1.0
        dg = 1.0
    sig = np.empty(3)
    sig[0], sig[1], sig[2] = g_over_n * ux, g_over_n * uy, g_over_n * uz
    sig_info[0], sig_info[1], sig_info[2], sig_info[3], sig_info[4] = ux, uy, uz, g_over_n, dg
    # d/dt sigma(u) = (g/n) u_dot + (g' - g/n) (u_hat . u_dot) u_hat, u_dot = lam e1_dot
    ud0, ud1, ud2 = lam * e1_dot[0], lam * e1_dot[1], lam * e1_dot[2]
    proj = 0.0 if n <= 1e-12 else (ux * ud0 + uy * ud1 + uz * ud2) / (n * n)
    sig_dot = np.empty(3)
    sig_dot[0] = g_over_n * ud0 + (dg - g_over_n) * proj * ux
    sig_dot[1] = g_over_n * ud1 + (dg - g_over_n) * proj * uy
    sig_dot[2] = g_over_n * ud2 + (dg - g_over_n) * proj * uz
    ss = 0.0
    e1e2 = 0.0
    ee = 0.0
    for i in range(3):
        s1[i] = sig[i] + e1_dot[i]
        ss += s1[i] * s1[i]
        e1h = sig[i] / lam  # the (bounded) position error seen by the law
        e1e2 += e1h * (s1[i] - k1 * e1h)  # e2 = S1 - k1 e1
        ee += e1[i] * e1[i]
    corr = e1e2 / (ss + eps)
    for i in range(3):
        a_d[i] = (-sig_dot[i] + acc_ref[i] - k2 * s1[i]
                  - (eta1 + d_v) * switch(s1[i], phi1, use_sat) - s1[i] * corr)
    a_d[2] += GRAVITY_MPS2
    s_lin = 0.0
    for i in range(3):
        x = lam * e1[i] + e1_dot[i]
        s_lin += x * x
    return 0.5 * (ee + s_lin)


@jit
def sigma_jacobian(sig_info: FloatArray, x: FloatArray, out: FloatArray) -> None:
    """out = J_sigma(u) x, the Jacobian of the smooth saturation at u applied to x."""
    ux, uy, uz, g_over_n, dg = sig_info[0], sig_info[1], sig_info[2], sig_info[3], sig_info[4]
    nn = ux * ux + uy * uy + uz * uz
    proj = 0.0 if nn <= 1e-24 else (ux * x[0] + uy * x[1] + uz * x[2]) / nn
    out[0] = g_over_n * x[0] + (dg - g_over_n) * proj * ux
    out[1] = g_over_n * x[1] + (dg - g_over_n) * proj * uy
    out[2] = g_over_n * x[2] + (dg - g_over_n) * proj * uz


@jit
def model_accel_jerk(att: FloatArray, rate: FloatArray, thrust_n: float, thrust_rate_nps: float, mass_kg: float,
                     acc: FloatArray, jerk: FloatArray) -> None:
    """Predicted acceleration (T/m) b3 - G and jerk (T_dot/m) b3 + (T/m)(q b1 - p b2) (ENU).

    Drag and disturbances are left out: they are what the sliding terms reject.
    """
    cf, sf = math.cos(att[0]), math.sin(att[0])
    ct, st = math.cos(att[1]), math.sin(att[1])
    cp, sp = math.cos(att[2]), math.sin(att[2])
    b1x, b1y, b1z = cp * ct, sp * ct, -st
    b2x, b2y, b2z = cp * st * sf - sp * cf, sp * st * sf + cp * cf, ct * sf
    b3x, b3y, b3z = cp * st * cf + sp * sf, sp * st * cf - cp * sf, ct * cf
    a = thrust_n / mass_kg
    ad = thrust_rate_nps / mass_kg
    p, q = rate[0], rate[1]
    acc[0], acc[1], acc[2] = a * b3x, a * b3y, a * b3z - GRAVITY_MPS2
    jerk[0] = ad * b3x + a * (q * b1x - p * b2x)
    jerk[1] = ad * b3y + a * (q * b1y - p * b2y)
    jerk[2] = ad * b3z + a * (q * b1z - p * b2z)


@jit
def model_setpoint_derivatives(a_d: FloatArray, yaw_d: float, yaw_rate_d: float, e1_dot: FloatArray,
                               e1_ddot: FloatArray, e1_dddot: FloatArray, jerk_ref: FloatArray, k2: float,
                               lam: float, sig_info: FloatArray, mass_kg: float, prm: FloatArray,
                               out_dot: FloatArray, out_ddot: FloatArray) -> None:
    """Theta_d_dot and Theta_d_ddot from the predicted derivatives of a_d (no differencing).

    a_d_dot = j_ref - J_s lam e1_ddot - k2 (J_s lam e1_dot + e1_ddot) and
    a_d_ddot = -J_s lam e1_dddot - k2 (J_s lam e1_ddot + e1_dddot) (J_s held constant,
    the reference snap and the switching-term derivatives neglected), then the set-point
    extraction is differenced centrally along a_d(t + h) = a_d + h a_d_dot + h^2/2 a_d_ddot.
    """
    t1 = np.empty(3)
    t2 = np.empty(3)
    t3 = np.empty(3)
    sigma_jacobian(sig_info, lam * e1_ddot, t1)
    sigma_jacobian(sig_info, lam * e1_dot, t2)
    sigma_jacobian(sig_info, lam * e1_dddot, t3)
    ad1 = jerk_ref - t1 - k2 * (t2 + e1_ddot)
    ad2 = -t3 - k2 * (t1 + e1_dddot)
    h = 1e-3
    ap = a_d + h * ad1 + 0.5 * h * h * ad2
    am = a_d - h * ad1 + 0.5 * h * h * ad2
    f0 = np.empty(7)
    fp = np.empty(7)
    fm = np.empty(7)
    thrust_and_attitude(a_d, yaw_d, mass_kg, prm[P_MAX_THRUST], prm[P_MIN_THRUST], prm[P_MAX_TILT],
                        prm[P_MIN_AZ], f0)
    thrust_and_attitude(ap, yaw_d + h * yaw_rate_d, mass_kg, prm[P_MAX_THRUST], prm[P_MIN_THRUST],
                        prm[P_MAX_TILT], prm[P_MIN_AZ], fp)
    thrust_and_attitude(am, yaw_d - h * yaw_rate_d, mass_kg, prm[P_MAX_THRUST], prm[P_MIN_THRUST],
                        prm[P_MAX_TILT], prm[P_MIN_AZ], fm)
    for i in range(3):
        dp = wrap_angle(fp[4 + i] - f0[4 + i])
        dm = wrap_angle(fm[4 + i] - f0[4 + i])
        out_dot[i] = (dp - dm) / (2.0 * h)
        out_ddot[i] = (dp + dm) / (h * h)


@jit
def attitude_law(att: FloatArray, rate: FloatArray, att_d: FloatArray, att_d_dot: FloatArray,
                 att_d_ddot: FloatArray, inertia: FloatArray, c2: float, k3: float, k4: float, eta2: float,
                 d_w: float, phi2: float, use_sat: bool, eps: float, min_cos_pitch: float,
                 tau: FloatArray) -> float:
    """Body torque J Gamma (N m, before clipping) into ``tau``; returns V2."""
    phi, theta = att[0], att[1]
    w = euler_rate_matrix(phi, theta, min_cos_pitch)
    eul_dot = w @ rate
    wdot = euler_rate_matrix_dot(phi, theta, eul_dot[0], eul_dot[1], min_cos_pitch)
    wdot_w = wdot @ rate
    lam = k3 + c2
    e3 = np.empty(3)
    e3_dot = np.empty(3)
    s2 = np.empty(3)
    sw = np.empty(3)
    ss = 0.0
    e3e4 = 0.0
    ee = 0.0
    for i in range(3):
        e3[i] = wrap_angle(att[i] - att_d[i])
        e3_dot[i] = eul_dot[i] - att_d_dot[i]
        s2[i] = lam * e3[i] + e3_dot[i]
        sw[i] = d_w * switch(s2[i], phi2, use_sat)
        ss += s2[i] * s2[i]
        e3e4 += e3[i] * (e3_dot[i] + c2 * e3[i])
        ee += e3[i] * e3[i]
    corr = e3e4 / (ss + eps)
    w_sw = w @ sw
    rhs = np.empty(3)
    for i in range(3):
        rhs[i] = (-wdot_w[i] - lam * e3_dot[i] + att_d_ddot[i] - k4 * s2[i]
                  - eta2 * switch(s2[i], phi2, use_sat) - s2[i] * corr - w_sw[i])
    # W Gamma = -W f + rhs  =>  Gamma = -f + W^-1 rhs, f = -J^-1 (omega x J omega)
    w_inv_rhs = np.linalg.solve(w, rhs)
    jw0, jw1, jw2 = inertia[0] * rate[0], inertia[1] * rate[1], inertia[2] * rate[2]
    gyro0 = rate[1] * jw2 - rate[2] * jw1
    gyro1 = rate[2] * jw0 - rate[0] * jw2
    gyro2 = rate[0] * jw1 - rate[1] * jw0
    tau[0] = inertia[0] * w_inv_rhs[0] + gyro0
    tau[1] = inertia[1] * w_inv_rhs[1] + gyro1
    tau[2] = inertia[2] * w_inv_rhs[2] + gyro2
    return 0.5 * (ee + ss)


@jit
def smc_update(t_s: float, pos: FloatArray, vel: FloatArray, att: FloatArray, rate: FloatArray, mass_kg: float,
               inertia: FloatArray, pos_d: FloatArray, vel_d: FloatArray, acc_d: FloatArray, yaw_d: float,
               yaw_rate_d: float, prm: FloatArray, mem: FloatArray, out: FloatArray) -> None:
    """One step of the cascaded SMC: translational law, set-points, attitude law.

    Writes the thrust vector, collective thrust, attitude set-point, clipped
    moment, V1 and V2 into ``out`` (layout O_*). ``mem`` (MEM_SIZE) carries what
    the set-point derivatives need between calls (layout M_*).
    """
    use_sat = prm[P_USE_SAT] > 0.5
    first = mem[M_COUNT] < 0.5
    dt = t_s - mem[M_T]
    if first or not dt > 0.0:
        dt = prm[P_DT]
    # Reference acceleration feed-forward through a first-order filter (sampled
    # references carry finite-difference noise); its difference is the jerk feed-forward.
    acc_ref = np.empty(3)
    jerk_ref = np.zeros(3)
    alpha = dt / (prm[P_REF_FILTER] + dt)
    for i in range(3):
        acc_ref[i] = acc_d[i] if first else mem[M_ACC + i] + alpha * (acc_d[i] - mem[M_ACC + i])
        if not first:
            jerk_ref[i] = (acc_ref[i] - mem[M_ACC + i]) / dt
    e1 = pos - pos_d
    e1_dot = vel - vel_d
    a_d = np.empty(3)
    s1 = np.empty(3)
    sig_info = np.empty(5)
    v1 = translational_law(e1, e1_dot, acc_ref, prm[P_C1], prm[P_K1], prm[P_K2], prm[P_ETA1], prm[P_DV],
                           prm[P_PHI1], use_sat, prm[P_EPS], prm[P_VMAX], a_d, s1, sig_info)
    sp = np.empty(7)
    thrust_and_attitude(a_d, yaw_d, mass_kg, prm[P_MAX_THRUST], prm[P_MIN_THRUST], prm[P_MAX_TILT],
                        prm[P_MIN_AZ], sp)
    att_d = sp[4:7]
    att_d_dot = np.empty(3)
    att_d_ddot = np.empty(3)
    if prm[P_MODEL_FF] > 0.5:
        thrust_rate = 0.0
        thrust_now = sp[3] if first else mem[M_THRUST]
        if mem[M_COUNT] > 1.5:
            thrust_rate = (mem[M_THRUST] - mem[M_THRUST_PREV]) / dt
        acc = np.empty(3)
        jerk = np.empty(3)
        model_accel_jerk(att, rate, thrust_now, thrust_rate, mass_kg, acc, jerk)
        # Unmodelled acceleration (drag, wind): low-passed (measured dv/dt - model acceleration) of the
        # last period, so that a steady disturbance does not bias the predicted set-point rates.
        if prm[P_DIST_FILTER] > 0.0 and not first:
            beta = dt / (prm[P_DIST_FILTER] + dt)
            for i in range(3):
                seen = (vel[i] - mem[M_VEL + i]) / dt - mem[M_AMODEL + i]
                mem[M_DHAT + i] += beta * (seen - mem[M_DHAT + i])
        for i in range(3):
            mem[M_VEL + i] = vel[i]
            mem[M_AMODEL + i] = acc[i]
        e1_ddot = acc + mem[M_DHAT:M_DHAT + 3] - acc_ref
        e1_dddot = jerk - jerk_ref
        model_setpoint_derivatives(a_d, yaw_d, yaw_rate_d, e1_dot, e1_ddot, e1_dddot, jerk_ref, prm[P_K2],
                                   prm[P_K1] + prm[P_C1], sig_info, mass_kg, prm, att_d_dot, att_d_ddot)
    else:
        differentiate_setpoint(att_d, t_s, mem, prm[P_DT], prm[P_FILTER], att_d_dot, att_d_ddot)
    mem[M_THRUST_PREV] = mem[M_THRUST]
    mem[M_THRUST] = sp[3]
    for i in range(3):
        mem[M_ACC + i] = acc_ref[i]
    mem[M_T] = t_s
    mem[M_COUNT] = min(mem[M_COUNT] + 1.0, 2.0)
    tau = np.empty(3)
    v2 = attitude_law(att, rate, att_d, att_d_dot, att_d_ddot, inertia, prm[P_C2], prm[P_K3], prm[P_K4],
                      prm[P_ETA2], prm[P_DW], prm[P_PHI2], use_sat, prm[P_EPS], prm[P_MIN_COS], tau)
    clip_moment(tau, prm[P_MAX_MOMENT:P_MAX_MOMENT + 3])
    for i in range(3):
        out[O_THRUST + i] = sp[i]
        out[O_ATT_SP + i] = sp[4 + i]
        out[O_MOMENT + i] = tau[i]
    out[O_COLLECTIVE] = sp[3]
    out[O_V1] = v1
    out[O_V2] = v2


def lyapunov_v1(e1: FloatArray, e1_dot: FloatArray, c1: float, k1: float) -> float:
    """V1 = (|e1|^2 + |S1|^2) / 2 with S1 = (k1 + c1) e1 + e1_dot (m^2, m^2/s^2 mixed as in the paper)."""
    s1 = (k1 + c1) * np.asarray(e1) + np.asarray(e1_dot)
    return 0.5 * float(np.dot(e1, e1) + np.dot(s1, s1))


def tilt_of(att_rad: FloatArray) -> float:
    """Angle between body +z and world +z for ZYX Euler angles (rad)."""
    return math.acos(max(-1.0, min(1.0, math.cos(float(att_rad[0])) * math.cos(float(att_rad[1])))))

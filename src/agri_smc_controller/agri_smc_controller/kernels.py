"""Scalar kernels shared by the SMC and the PID baseline (numba-compiled).

Frames: ENU world, FLU body, ZYX Euler angles (roll phi, pitch theta, yaw psi).
Every function takes and returns plain floats and float64 arrays so that it can be
called (and unit-tested) from Python and from the other kernels.
"""

# ruff: noqa: PLR0917  (numba kernels take positional arguments only)

from __future__ import annotations

import math

import numpy as np

from agri_common.jit import jit
from agri_common.types import FloatArray


@jit
def wrap_angle(a: float) -> float:
    """Angle wrapped to (-pi, pi] (rad)."""
    return math.atan2(math.sin(a), math.cos(a))


@jit
def switch(s: float, phi: float, use_sat: bool) -> float:
    """Switching function: sat(s / phi) with a boundary layer, or sgn(s)."""
    if use_sat:
        x = s / phi
        return min(1.0, max(-1.0, x))
    if s > 0.0:
        return 1.0
    if s < 0.0:
        return -1.0
    return 0.0


@jit
def euler_rate_matrix(phi: float, theta: float, min_cos_pitch: float) -> FloatArray:
    """W with Theta_dot = W omega (ZYX Euler rates from FLU body rates).

    W is singular at theta = +-90 deg: |cos theta| is floored at ``min_cos_pitch``.
    """
    sp, cp = math.sin(phi), math.cos(phi)
    ct = math.cos(theta)
    if abs(ct) < min_cos_pitch:
        ct = min_cos_pitch if ct >= 0.0 else -min_cos_pitch
    tt = math.sin(theta) / ct
    w = np.empty((3, 3))
    w[0, 0], w[0, 1], w[0, 2] = 1.0, sp * tt, cp * tt
    w[1, 0], w[1, 1], w[1, 2] = 0.0, cp, -sp
    w[2, 0], w[2, 1], w[2, 2] = 0.0, sp / ct, cp / ct
    return w


@jit
def euler_rate_matrix_inv(phi: float, theta: float) -> FloatArray:
    """W^-1 (FLU body rates from ZYX Euler rates); defined for every attitude."""
    sp, cp = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    w = np.empty((3, 3))
    w[0, 0], w[0, 1], w[0, 2] = 1.0, 0.0, -st
    w[1, 0], w[1, 1], w[1, 2] = 0.0, cp, ct * sp
    w[2, 0], w[2, 1], w[2, 2] = 0.0, -sp, ct * cp
    return w


@jit
def euler_rate_matrix_dot(phi: float, theta: float, phi_dot: float, theta_dot: float,
                          min_cos_pitch: float) -> FloatArray:
    """dW/dt for Euler rates (phi_dot, theta_dot), with the same pitch guard as W."""
    sp, cp = math.sin(phi), math.cos(phi)
    st, ct = math.sin(theta), math.cos(theta)
    if abs(ct) < min_cos_pitch:
        ct = min_cos_pitch if ct >= 0.0 else -min_cos_pitch
    tt = st / ct
    sec2 = 1.0 / (ct * ct)
    w = np.zeros((3, 3))
    w[0, 1] = cp * phi_dot * tt + sp * theta_dot * sec2
    w[0, 2] = -sp * phi_dot * tt + cp * theta_dot * sec2
    w[1, 1] = -sp * phi_dot
    w[1, 2] = -cp * phi_dot
    w[2, 1] = (cp * phi_dot * ct + sp * st * theta_dot) * sec2
    w[2, 2] = (-sp * phi_dot * ct + cp * st * theta_dot) * sec2
    return w


@jit
def thrust_and_attitude(a_d: FloatArray, yaw_rad: float, mass_kg: float, max_thrust_n: float,
                        min_thrust_n: float, max_tilt_rad: float, min_vertical_accel_mps2: float,
                        out: FloatArray) -> None:
    """Thrust vector and roll/pitch set-points for a desired acceleration.

    ``a_d`` is the desired specific thrust (gravity compensation included, ENU,
    m/s^2), ``yaw_rad`` the heading set-point (from the path). Limits, in order:
    upward component >= ``min_vertical_accel_mps2``, tilt <= ``max_tilt_rad``
    (horizontal part scaled down), magnitude in [min_thrust_n, max_thrust_n]
    (direction kept). Roll and pitch are extracted given yaw (the paper's
    psi_d/phi_d/theta_d formulas with psi_d from the path and atan2):
    phi = asin((a_x sin psi - a_y cos psi) / |a|),
    theta = atan2(a_x cos psi + a_y sin psi, a_z).

    Writes ``out[0:3]`` thrust vector (N), ``out[3]`` its magnitude (N),
    ``out[4:7]`` roll, pitch, yaw set-points (rad).
    """
    ax, ay, az = a_d[0], a_d[1], a_d[2]
    az = max(az, min_vertical_accel_mps2)
    h = math.sqrt(ax * ax + ay * ay)
    h_max = az * math.tan(max_tilt_rad)
    if h > h_max:
        ax *= h_max / h
        ay *= h_max / h
    n = math.sqrt(ax * ax + ay * ay + az * az)
    thrust = mass_kg * n
    thrust_sat = min(max(thrust, min_thrust_n), max_thrust_n)
    scale = thrust_sat / thrust
    out[0], out[1], out[2] = mass_kg * ax * scale, mass_kg * ay * scale, mass_kg * az * scale
    out[3] = thrust_sat
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    s = (ax * sy - ay * cy) / n
    out[4] = math.asin(min(1.0, max(-1.0, s)))
    out[5] = math.atan2(ax * cy + ay * sy, az)
    out[6] = wrap_angle(yaw_rad)


@jit
def differentiate_setpoint(att_d: FloatArray, t_s: float, mem: FloatArray, dt_nominal_s: float,
                           filter_s: float, out_dot: FloatArray, out_ddot: FloatArray) -> None:
    """First and second time derivatives of the attitude set-points by differencing.

    ``mem`` holds [prev att_d (3), prev att_d_dot (3), prev t, count]. The first
    call gives zero derivatives, the second a first derivative only. A first-order
    filter of time constant ``filter_s`` smooths each difference (0 = none).
    """
    count = mem[7]
    dt = t_s - mem[6]
    if not dt > 0.0:
        dt = dt_nominal_s
    alpha = dt / (filter_s + dt)
    for i in range(3):
        if count < 1.0:
            out_dot[i] = 0.0
            out_ddot[i] = 0.0
        else:
            raw = wrap_angle(att_d[i] - mem[i]) / dt
            out_dot[i] = mem[3 + i] + alpha * (raw - mem[3 + i]) if count >= 2.0 else raw
            out_ddot[i] = (out_dot[i] - mem[3 + i]) / dt if count >= 2.0 else 0.0
        mem[i] = att_d[i]
        mem[3 + i] = out_dot[i]
    mem[6] = t_s
    mem[7] = min(count + 1.0, 2.0)


@jit
def clip_moment(tau: FloatArray, max_moment_nm: FloatArray) -> None:
    """Clip each body moment to +-max_moment_nm in place (N m)."""
    for i in range(3):
        tau[i] = min(max(tau[i], -max_moment_nm[i]), max_moment_nm[i])


"""The fused RK4 substep: all four stages of one substep in one loop over the lanes.

One iteration computes a lane's whole RK4 substep (four derivatives, the stage states
and the RK4 sum) in registers and writes only the result, to rows ``R_Y``: no stage
state goes through memory. The sin/cos of each stage's Euler angles come from the
control step's base by angle addition with the degree-9/10 Taylor polynomials of
the increment (truncation below 3e-19 up to ``FAST_DELTA_MAX`` = 0.1 rad). The
function returns how many lanes went beyond that (a float sum, which LLVM
vectorises); :func:`agri_sim.kernels.advance` then discards the result and redoes
the substep with :func:`agri_sim.kernels_staged.staged_substep`, which is exact for
any rate. The equations are those of :func:`agri_sim.dynamics.dynamics`.

Two compiled variants: without motor lag (the default; the applied thrust and torque
are the held command and their rows are not integrated) and with it.
"""

# ruff: noqa: PLR0917  (numba kernels take positional arguments only)
from __future__ import annotations

import math

from agri_common.jit import jit_fast as njit
from agri_common.jit import jit_fast_inline as njit_inline
from agri_common.types import FloatArray
from agri_sim.kernel_layout import (
    CHUNK,
    FAST_DELTA_MAX,
    R_BASE,
    R_BC,
    R_BS,
    R_NOISE,
    R_SPRAY,
    R_U,
    R_WIND,
    R_Y,
    cos_fast,
    sin_fast,
)

__all__ = ["fused_substep", "fused_substep_lag"]

Derivative = tuple[float, float, float, float, float, float, float, float, float, float, float, float, float, float,
                   float]


@njit_inline
def _trig(ang: float, base: float, bc: float, bs: float) -> tuple[float, float, float]:  # pragma: no cover - numba
    """cos, sin of ``ang`` from the base angle and its cos/sin; and |ang - base|."""
    d = ang - base
    z = d * d
    sd = sin_fast(d, z)
    cd = cos_fast(z)
    return bc * cd - bs * sd, bs * cd + bc * sd, abs(d)


@njit_inline
def _deriv(w: FloatArray, lane: int, vx: float, vy: float, vz: float, phi: float, th: float, psi: float, p: float,
           q: float, r: float, tank: float, thr: float, mo0: float, mo1: float, mo2: float, P: FloatArray,
           lag: bool) -> Derivative:  # pragma: no cover - numba
    """x_dot rows 3..16 of one lane at a stage state, and 1.0 if an angle is beyond FAST_DELTA_MAX.

    (Rows 0..2 of x_dot are the velocity itself.) The per-lane inputs that the substep
    holds (command, wind, d_v, d_omega, valve, base trig) are read from the work rows;
    LLVM keeps them in registers across the four stages."""
    dry, rho, jd0, jd1, jd2, jt0, jt1, jt2 = P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7]
    c_x, c_y, c_z, flow, tau, g = P[8], P[9], P[10], P[11], P[12], P[13]
    u0, u1, u2, u3 = (w[R_U * CHUNK + lane], w[(R_U + 1) * CHUNK + lane], w[(R_U + 2) * CHUNK + lane],
                      w[(R_U + 3) * CHUNK + lane])
    liquid = max(tank, 0.0) * rho
    mass = dry + liquid
    j0 = jd0 + liquid * jt0
    j1 = jd1 + liquid * jt1
    j2 = jd2 + liquid * jt2
    if lag:
        thrust, m0, m1, m2 = thr, mo0, mo1, mo2
        k13 = (u0 - thr) / tau
        k14 = (u1 - mo0) / tau
        k15 = (u2 - mo1) / tau
        k16 = (u3 - mo2) / tau
    else:
        thrust, m0, m1, m2 = u0, u1, u2, u3
        k13 = k14 = k15 = k16 = 0.0
    cphi, sphi, d0 = _trig(phi, w[R_BASE * CHUNK + lane], w[R_BC * CHUNK + lane], w[R_BS * CHUNK + lane])
    cth, sth, d1 = _trig(th, w[(R_BASE + 1) * CHUNK + lane], w[(R_BC + 1) * CHUNK + lane],
                         w[(R_BS + 1) * CHUNK + lane])
    cpsi, spsi, d2 = _trig(psi, w[(R_BASE + 2) * CHUNK + lane], w[(R_BC + 2) * CHUNK + lane],
                           w[(R_BS + 2) * CHUNK + lane])
    far = 1.0 if (d0 > FAST_DELTA_MAX or d1 > FAST_DELTA_MAX or d2 > FAST_DELTA_MAX) else 0.0
    b0 = cpsi * sth * cphi + spsi * sphi
    b1 = spsi * sth * cphi - cpsi * sphi
    b2 = cth * cphi
    rx = vx - w[R_WIND * CHUNK + lane]
    ry = vy - w[(R_WIND + 1) * CHUNK + lane]
    rz = vz - w[(R_WIND + 2) * CHUNK + lane]
    speed = math.sqrt(rx * rx + ry * ry + rz * rz)
    acc = thrust / mass
    k3 = acc * b0 + (-c_x * rx * speed) / mass + w[R_NOISE * CHUNK + lane]
    k4 = acc * b1 + (-c_y * ry * speed) / mass + w[(R_NOISE + 1) * CHUNK + lane]
    k5 = acc * b2 + (-c_z * rz * speed) / mass + w[(R_NOISE + 2) * CHUNK + lane] - g
    cg = cth if abs(cth) >= 1e-6 else math.copysign(1e-6, cth)
    tth = sth / cg
    k6 = p + sphi * tth * q + cphi * tth * r
    k7 = cphi * q - sphi * r
    k8 = (sphi * q + cphi * r) / cg
    h0, h1, h2 = j0 * p, j1 * q, j2 * r
    k9 = (-(q * h2 - r * h1) + m0) / j0 + w[(R_NOISE + 3) * CHUNK + lane]
    k10 = (-(r * h0 - p * h2) + m1) / j1 + w[(R_NOISE + 4) * CHUNK + lane]
    k11 = (-(p * h1 - q * h0) + m2) / j2 + w[(R_NOISE + 5) * CHUNK + lane]
    k12 = -flow if (w[R_SPRAY * CHUNK + lane] > 0.5 and tank > 0.0) else 0.0
    return (k3, k4, k5, k6, k7, k8, k9, k10, k11, k12, k13, k14, k15, k16, far)


@njit_inline
def _substep(w: FloatArray, m: int, P: FloatArray, h: float, lag: bool) -> tuple[float, float]:  # pragma: no cover
    """RK4 substep of ``h`` for ``m`` lanes: state rows R_X -> rows R_Y (tank floored at 0).

    Returns (lanes with an angle beyond FAST_DELTA_MAX at some stage, lanes below z = 0)."""
    half = 0.5 * h
    sixth = h / 6.0
    farsum = 0.0
    below = 0.0
    for lane in range(m):
        x0, x1, x2 = w[lane], w[CHUNK + lane], w[2 * CHUNK + lane]
        vx, vy, vz = w[3 * CHUNK + lane], w[4 * CHUNK + lane], w[5 * CHUNK + lane]
        a0, a1, a2 = w[6 * CHUNK + lane], w[7 * CHUNK + lane], w[8 * CHUNK + lane]
        p, q, r = w[9 * CHUNK + lane], w[10 * CHUNK + lane], w[11 * CHUNK + lane]
        tk = w[12 * CHUNK + lane]
        if lag:
            t0, e0, e1, e2 = w[13 * CHUNK + lane], w[14 * CHUNK + lane], w[15 * CHUNK + lane], w[16 * CHUNK + lane]
        else:
            t0 = e0 = e1 = e2 = 0.0
        # stage 1 (k1 at x); s* accumulate k1 + 2 k2 + 2 k3
        k = _deriv(w, lane, vx, vy, vz, a0, a1, a2, p, q, r, tk, t0, e0, e1, e2, P, lag)
        s0, s1, s2 = vx, vy, vz
        s3, s4, s5, s6, s7, s8, s9, s10, s11, s12, s13, s14, s15, s16 = (
            k[0], k[1], k[2], k[3], k[4], k[5], k[6], k[7], k[8], k[9], k[10], k[11], k[12], k[13])
        far = k[14]
        # stage 2 at x + h/2 k1
        y3, y4, y5 = vx + half * k[0], vy + half * k[1], vz + half * k[2]
        k = _deriv(w, lane, y3, y4, y5, a0 + half * k[3], a1 + half * k[4], a2 + half * k[5], p + half * k[6],
                   q + half * k[7], r + half * k[8], tk + half * k[9], t0 + half * k[10], e0 + half * k[11],
                   e1 + half * k[12], e2 + half * k[13], P, lag)
        s0, s1, s2 = s0 + 2.0 * y3, s1 + 2.0 * y4, s2 + 2.0 * y5
        s3, s4, s5, s6, s7 = s3 + 2.0 * k[0], s4 + 2.0 * k[1], s5 + 2.0 * k[2], s6 + 2.0 * k[3], s7 + 2.0 * k[4]
        s8, s9, s10, s11 = s8 + 2.0 * k[5], s9 + 2.0 * k[6], s10 + 2.0 * k[7], s11 + 2.0 * k[8]
        s12, s13, s14 = s12 + 2.0 * k[9], s13 + 2.0 * k[10], s14 + 2.0 * k[11]
        s15, s16 = s15 + 2.0 * k[12], s16 + 2.0 * k[13]
        far += k[14]
        # stage 3 at x + h/2 k2
        y3, y4, y5 = vx + half * k[0], vy + half * k[1], vz + half * k[2]
        k = _deriv(w, lane, y3, y4, y5, a0 + half * k[3], a1 + half * k[4], a2 + half * k[5], p + half * k[6],
                   q + half * k[7], r + half * k[8], tk + half * k[9], t0 + half * k[10], e0 + half * k[11],
                   e1 + half * k[12], e2 + half * k[13], P, lag)
        s0, s1, s2 = s0 + 2.0 * y3, s1 + 2.0 * y4, s2 + 2.0 * y5
        s3, s4, s5, s6, s7 = s3 + 2.0 * k[0], s4 + 2.0 * k[1], s5 + 2.0 * k[2], s6 + 2.0 * k[3], s7 + 2.0 * k[4]
        s8, s9, s10, s11 = s8 + 2.0 * k[5], s9 + 2.0 * k[6], s10 + 2.0 * k[7], s11 + 2.0 * k[8]
        s12, s13, s14 = s12 + 2.0 * k[9], s13 + 2.0 * k[10], s14 + 2.0 * k[11]
        s15, s16 = s15 + 2.0 * k[12], s16 + 2.0 * k[13]
        far += k[14]
        # stage 4 at x + h k3
        y3, y4, y5 = vx + h * k[0], vy + h * k[1], vz + h * k[2]
        k = _deriv(w, lane, y3, y4, y5, a0 + h * k[3], a1 + h * k[4], a2 + h * k[5], p + h * k[6], q + h * k[7],
                   r + h * k[8], tk + h * k[9], t0 + h * k[10], e0 + h * k[11], e1 + h * k[12], e2 + h * k[13],
                   P, lag)
        far += k[14]
        d = R_Y * CHUNK + lane
        w[d] = x0 + sixth * (s0 + y3)
        w[d + CHUNK] = x1 + sixth * (s1 + y4)
        z_new = x2 + sixth * (s2 + y5)
        w[d + 2 * CHUNK] = z_new
        w[d + 3 * CHUNK] = vx + sixth * (s3 + k[0])
        w[d + 4 * CHUNK] = vy + sixth * (s4 + k[1])
        w[d + 5 * CHUNK] = vz + sixth * (s5 + k[2])
        w[d + 6 * CHUNK] = a0 + sixth * (s6 + k[3])
        w[d + 7 * CHUNK] = a1 + sixth * (s7 + k[4])
        w[d + 8 * CHUNK] = a2 + sixth * (s8 + k[5])
        w[d + 9 * CHUNK] = p + sixth * (s9 + k[6])
        w[d + 10 * CHUNK] = q + sixth * (s10 + k[7])
        w[d + 11 * CHUNK] = r + sixth * (s11 + k[8])
        w[d + 12 * CHUNK] = max(tk + sixth * (s12 + k[9]), 0.0)
        if lag:
            w[d + 13 * CHUNK] = t0 + sixth * (s13 + k[10])
            w[d + 14 * CHUNK] = e0 + sixth * (s14 + k[11])
            w[d + 15 * CHUNK] = e1 + sixth * (s15 + k[12])
            w[d + 16 * CHUNK] = e2 + sixth * (s16 + k[13])
        farsum += far
        below += 1.0 if z_new < 0.0 else 0.0
    return farsum, below


@njit
def fused_substep(w: FloatArray, m: int, P: FloatArray, h: float) -> tuple[float, float]:  # pragma: no cover
    """:func:`_substep` without motor lag (rows 13..16 are not touched)."""
    return _substep(w, m, P, h, False)


@njit
def fused_substep_lag(w: FloatArray, m: int, P: FloatArray, h: float) -> tuple[float, float]:  # pragma: no cover
    """:func:`_substep` with first-order motor lag (rows 13..16 integrated)."""
    return _substep(w, m, P, h, True)

"""The staged RK4 substep: the exact fall-back of :mod:`agri_sim.kernels_fused`.

Each RK4 stage is one loop over the lanes (derivative, stage state and RK4 sum in
the same pass), writing its stage state to the work buffer. Before each stage, the
sin/cos of the stage's Euler angles come from the base (the control step's start)
by angle addition with the degree-13/14 Taylor polynomials of the increment (exact
to 1e-20 up to ``TRIG_DELTA_MAX`` = 0.3 rad), and a lane whose increment is larger
takes exact ``math.sin/cos`` in a scalar fix-up pass. So this path is exact for any
body rate; :func:`agri_sim.kernels.advance` runs it for a substep in which some lane
turned beyond ``FAST_DELTA_MAX`` from its base (faster than about 10 rad/s).
"""

# ruff: noqa: PLR0917  (numba kernels take positional arguments only)
from __future__ import annotations

import math

from agri_common.jit import jit_fast as njit
from agri_common.jit import jit_fast_inline as njit_inline
from agri_common.types import FloatArray
from agri_sim.kernel_layout import (
    CHUNK,
    R_A,
    R_ACC,
    R_B,
    R_BASE,
    R_BC,
    R_BS,
    R_NOISE,
    R_SPRAY,
    R_TC,
    R_TS,
    R_U,
    R_WIND,
    R_X,
    TRIG_DELTA_MAX,
    cos_small,
    sin_small,
)

__all__ = ["staged_substep"]


@njit_inline
def _rot(w: FloatArray, a: int, lane: int, src: int) -> float:  # pragma: no cover - numba
    """cos/sin of angle ``a`` of the state rows ``src`` from the base; returns |d|."""
    d = w[(src + 6 + a) * CHUNK + lane] - w[(R_BASE + a) * CHUNK + lane]
    z = d * d
    sd = sin_small(d, z)
    cd = cos_small(z)
    bc, bs = w[(R_BC + a) * CHUNK + lane], w[(R_BS + a) * CHUNK + lane]
    w[(R_TC + a) * CHUNK + lane] = bc * cd - bs * sd
    w[(R_TS + a) * CHUNK + lane] = bs * cd + bc * sd
    return float(abs(d))


@njit_inline
def _trig(w: FloatArray, m: int, src: int) -> float:  # pragma: no cover - numba
    """cos/sin of the Euler angles in rows ``src + 6..8`` into the R_TC/R_TS rows; returns how
    many lanes have an increment beyond TRIG_DELTA_MAX (a sum, not a max: without the
    'nnan' fast-math flag LLVM vectorises a float sum but not a max reduction)."""
    far = 0.0
    for lane in range(m):
        d0 = _rot(w, 0, lane, src)
        d1 = _rot(w, 1, lane, src)
        d2 = _rot(w, 2, lane, src)
        far += 1.0 if (d0 > TRIG_DELTA_MAX or d1 > TRIG_DELTA_MAX or d2 > TRIG_DELTA_MAX) else 0.0
    return far


@njit
def _trig_exact(w: FloatArray, m: int, src: int) -> None:  # pragma: no cover - numba
    """Exact cos/sin for the lanes whose increment is beyond TRIG_DELTA_MAX."""
    for a in range(3):
        for lane in range(m):
            ang = w[(src + 6 + a) * CHUNK + lane]
            if abs(ang - w[(R_BASE + a) * CHUNK + lane]) > TRIG_DELTA_MAX:
                w[(R_TC + a) * CHUNK + lane] = math.cos(ang)
                w[(R_TS + a) * CHUNK + lane] = math.sin(ang)


@njit_inline
def _emit(w: FloatArray, a: int, lane: int, k: float, dst: int, c: float, mode: int) -> None:  # pragma: no cover
    """Component ``a`` of one RK4 stage: mode 0 first stage, 1 middle, 2 last (into R_X)."""
    j = a * CHUNK + lane
    if mode == 2:
        w[j] = w[j] + c * (w[R_ACC * CHUNK + j] + k)
    else:
        if mode == 0:
            w[R_ACC * CHUNK + j] = k
        else:
            w[R_ACC * CHUNK + j] += 2.0 * k
        w[dst * CHUNK + j] = w[j] + c * k


@njit_inline
def _stage(w: FloatArray, m: int, P: FloatArray, src: int, dst: int, c: float, mode: int) -> None:  # pragma: no cover
    """One RK4 stage for ``m`` lanes: f(state rows ``src``), fused with the stage update
    (parameters read into locals first, as in :func:`_wind`)."""
    dry, rho, jd0, jd1, jd2, jt0, jt1, jt2 = P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7]
    c_x, c_y, c_z, flow, tau, g = P[8], P[9], P[10], P[11], P[12], P[13]
    for lane in range(m):
        s = src * CHUNK + lane
        tank = max(w[s + 12 * CHUNK], 0.0)
        liquid = tank * rho
        mass = dry + liquid
        j0 = jd0 + liquid * jt0
        j1 = jd1 + liquid * jt1
        j2 = jd2 + liquid * jt2
        u0 = w[R_U * CHUNK + lane]
        u1 = w[(R_U + 1) * CHUNK + lane]
        u2 = w[(R_U + 2) * CHUNK + lane]
        u3 = w[(R_U + 3) * CHUNK + lane]
        if tau > 0.0:
            thrust = w[s + 13 * CHUNK]
            m0 = w[s + 14 * CHUNK]
            m1 = w[s + 15 * CHUNK]
            m2 = w[s + 16 * CHUNK]
            k13 = (u0 - thrust) / tau
            k14 = (u1 - m0) / tau
            k15 = (u2 - m1) / tau
            k16 = (u3 - m2) / tau
        else:
            thrust, m0, m1, m2 = u0, u1, u2, u3
            k13 = k14 = k15 = k16 = 0.0
        cphi, sphi = w[R_TC * CHUNK + lane], w[R_TS * CHUNK + lane]
        cth, sth = w[(R_TC + 1) * CHUNK + lane], w[(R_TS + 1) * CHUNK + lane]
        cpsi, spsi = w[(R_TC + 2) * CHUNK + lane], w[(R_TS + 2) * CHUNK + lane]
        b0 = cpsi * sth * cphi + spsi * sphi
        b1 = spsi * sth * cphi - cpsi * sphi
        b2 = cth * cphi
        vx, vy, vz = w[s + 3 * CHUNK], w[s + 4 * CHUNK], w[s + 5 * CHUNK]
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
        p, q, r = w[s + 9 * CHUNK], w[s + 10 * CHUNK], w[s + 11 * CHUNK]
        k6 = p + sphi * tth * q + cphi * tth * r
        k7 = cphi * q - sphi * r
        k8 = (sphi * q + cphi * r) / cg
        h0, h1, h2 = j0 * p, j1 * q, j2 * r
        k9 = (-(q * h2 - r * h1) + m0) / j0 + w[(R_NOISE + 3) * CHUNK + lane]
        k10 = (-(r * h0 - p * h2) + m1) / j1 + w[(R_NOISE + 4) * CHUNK + lane]
        k11 = (-(p * h1 - q * h0) + m2) / j2 + w[(R_NOISE + 5) * CHUNK + lane]
        k12 = -flow if (w[R_SPRAY * CHUNK + lane] > 0.5 and w[s + 12 * CHUNK] > 0.0) else 0.0
        _emit(w, 0, lane, vx, dst, c, mode)
        _emit(w, 1, lane, vy, dst, c, mode)
        _emit(w, 2, lane, vz, dst, c, mode)
        _emit(w, 3, lane, k3, dst, c, mode)
        _emit(w, 4, lane, k4, dst, c, mode)
        _emit(w, 5, lane, k5, dst, c, mode)
        _emit(w, 6, lane, k6, dst, c, mode)
        _emit(w, 7, lane, k7, dst, c, mode)
        _emit(w, 8, lane, k8, dst, c, mode)
        _emit(w, 9, lane, k9, dst, c, mode)
        _emit(w, 10, lane, k10, dst, c, mode)
        _emit(w, 11, lane, k11, dst, c, mode)
        _emit(w, 12, lane, k12, dst, c, mode)
        _emit(w, 13, lane, k13, dst, c, mode)
        _emit(w, 14, lane, k14, dst, c, mode)
        _emit(w, 15, lane, k15, dst, c, mode)
        _emit(w, 16, lane, k16, dst, c, mode)


@njit_inline
def _trig_of(w: FloatArray, m: int, src: int) -> None:  # pragma: no cover - numba
    if _trig(w, m, src) > 0.0:
        _trig_exact(w, m, src)


@njit
def staged_substep(w: FloatArray, m: int, P: FloatArray, dt_s: float) -> None:  # pragma: no cover - numba
    """One RK4 substep of ``m`` lanes, in place on the state rows R_X (exact trig for fast lanes;
    tank floored at 0)."""
    half = 0.5 * dt_s
    sixth = dt_s / 6.0
    _trig_of(w, m, R_X)
    _stage(w, m, P, R_X, R_A, half, 0)
    _trig_of(w, m, R_A)
    _stage(w, m, P, R_A, R_B, half, 1)
    _trig_of(w, m, R_B)
    _stage(w, m, P, R_B, R_A, dt_s, 1)
    _trig_of(w, m, R_A)
    _stage(w, m, P, R_A, R_X, sixth, 2)
    for lane in range(m):
        w[12 * CHUNK + lane] = max(w[12 * CHUNK + lane], 0.0)

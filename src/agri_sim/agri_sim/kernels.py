"""numba kernel of the fleet dynamics: one call advances every drone by one control
period (``n_sub`` RK4 substeps with the command held), ground contact included.

The equations, layouts and ground rules are those of :mod:`agri_sim.dynamics` and
:mod:`agri_sim.reference` (the pure-numpy reference); the tests check that both
agree to 1e-12. Compiled with ``@njit(cache=True)``: the first call in a fresh
checkout compiles (about 10 s for this module) and writes the machine code to
``__pycache__``; later processes load it in well under a second.
:class:`agri_sim.fleet.FleetSim` calls the kernels once at construction so no
step pays that cost.

Why 20 drones cost about what one does (issue #5):

- Structure of arrays, drones innermost: the state of up to ``CHUNK`` drones sits
  in one flat work buffer, one row of ``CHUNK`` lanes per quantity, and every RK4
  stage is one fused loop over the lanes (derivative, stage state and RK4 sum in
  the same pass). The rows are a compile-time constant apart, so LLVM vectorises
  those loops (AVX2/AVX-512) without run-time alias checks.
- No trig in the stages: sin/cos of the three Euler angles are computed exactly
  once per drone per control period (the *base*); each stage gets them by the
  angle-addition formulas from the base and the increment d = angle - base,
  whose sin/cos are Taylor polynomials (to d^13 / d^14, truncation below 1e-20
  for |d| <= ``TRIG_DELTA_MAX``). A lane whose increment is larger (faster than
  about 30 rad/s) takes exact ``math.sin/cos`` in a scalar fix-up pass. The
  1-cos gust shape is evaluated the same way from its own base phase.
- The ground and lift-off rules are branches, so they run in scalar passes that
  only test a flag or z < 0 per lane.

Ground (per substep, after RK4):
- a drone below z = 0 is put back on z = 0; if its speed is at most the
  touchdown speed it is *landed* (velocity, body rates, roll and pitch zeroed),
  else its downward velocity is cancelled and the contact speed recorded;
- a landed drone stays put (position, yaw; the tank and motor states still
  evolve) until its applied thrust exceeds its weight, then it lifts off.
"""

# ruff: noqa: PLR0917  (numba kernels take positional arguments only)
from __future__ import annotations

import math

import numpy as np

from agri_common.jit import jit_fast as njit
from agri_common.jit import jit_fast_inline as njit_inline
from agri_common.types import FloatArray
from agri_sim.hover_kernel import hover_track

__all__ = ["CHUNK", "TRIG_DELTA_MAX", "WORK_SIZE", "advance", "hover_track", "new_work"]

TWO_PI = 2.0 * math.pi
"""A full turn (rad)."""

CHUNK = 32
"""Drones per pass of the kernel (lanes of a work row)."""
TRIG_DELTA_MAX = 0.3
"""Largest angle increment (rad) from the base that the Taylor polynomials take."""

# Rows of the work buffer (each CHUNK lanes long).
_X = 0  # 17 rows: the state being integrated
_A = 17  # 17 rows: RK4 stage state (ping)
_B = 34  # 17 rows: RK4 stage state (pong)
_ACC = 51  # 17 rows: k1 + 2 k2 + 2 k3
_U = 68  # saturated thrust (N), moments (N m)
_SPRAY = 72  # valve 0/1
_NOISE = 73  # d_v (3), d_omega (3)
_WIND = 79  # wind of the current substep (3)
_BASE = 82  # base Euler angles (3)
_BC = 85  # cos of the base angles (3)
_BS = 88  # sin of the base angles (3)
_TC = 91  # cos of the stage angles (3)
_TS = 94  # sin of the stage angles (3)
_GAMP = 97  # gust amplitude (3)
_GPH = 100  # gust base phase (rad), its cos, its sin
_GSTART = 103
_GDUR = 104
_GEXACT = 105  # 1: this lane's gust phase moves too fast for the polynomials
_SAVE = 106  # landed drones: x, y, z, yaw before the substep
NW = 110
WORK_SIZE = NW * CHUNK
"""Length of the flat float64 work buffer :func:`advance` needs (see :func:`new_work`)."""

# Taylor coefficients of sin(d) / d and cos(d) in z = d^2.
_S3, _S5, _S7, _S9, _S11, _S13 = (-1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0, -1.0 / 39916800.0,
                                  1.0 / 6227020800.0)
_C2, _C4, _C6, _C8, _C10, _C12, _C14 = (-0.5, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0, -1.0 / 3628800.0,
                                        1.0 / 479001600.0, -1.0 / 87178291200.0)


def new_work() -> FloatArray:
    """A zeroed work buffer for :func:`advance` (allocate once, reuse every step)."""
    return np.zeros(WORK_SIZE)


@njit_inline
def _sin_small(d: float, z: float) -> float:  # pragma: no cover - numba
    return d + d * z * (_S3 + z * (_S5 + z * (_S7 + z * (_S9 + z * (_S11 + z * _S13)))))


@njit_inline
def _cos_small(z: float) -> float:  # pragma: no cover - numba
    return 1.0 + z * (_C2 + z * (_C4 + z * (_C6 + z * (_C8 + z * (_C10 + z * (_C12 + z * _C14))))))


@njit_inline
def _rot(w: FloatArray, a: int, lane: int, src: int) -> float:  # pragma: no cover - numba
    """cos/sin of angle ``a`` of the state rows ``src`` from the base; returns |d|."""
    d = w[(src + 6 + a) * CHUNK + lane] - w[(_BASE + a) * CHUNK + lane]
    z = d * d
    sd = _sin_small(d, z)
    cd = _cos_small(z)
    bc, bs = w[(_BC + a) * CHUNK + lane], w[(_BS + a) * CHUNK + lane]
    w[(_TC + a) * CHUNK + lane] = bc * cd - bs * sd
    w[(_TS + a) * CHUNK + lane] = bs * cd + bc * sd
    return float(abs(d))


@njit_inline
def _trig(w: FloatArray, m: int, src: int) -> float:  # pragma: no cover - numba
    """cos/sin of the Euler angles in rows ``src + 6..8`` into the _TC/_TS rows; returns how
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
            if abs(ang - w[(_BASE + a) * CHUNK + lane]) > TRIG_DELTA_MAX:
                w[(_TC + a) * CHUNK + lane] = math.cos(ang)
                w[(_TS + a) * CHUNK + lane] = math.sin(ang)


@njit_inline
def _emit(w: FloatArray, a: int, lane: int, k: float, dst: int, c: float, mode: int) -> None:  # pragma: no cover
    """Component ``a`` of one RK4 stage: mode 0 first stage, 1 middle, 2 last (into _X)."""
    j = a * CHUNK + lane
    if mode == 2:
        w[j] = w[j] + c * (w[_ACC * CHUNK + j] + k)
    else:
        if mode == 0:
            w[_ACC * CHUNK + j] = k
        else:
            w[_ACC * CHUNK + j] += 2.0 * k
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
        u0 = w[_U * CHUNK + lane]
        u1 = w[(_U + 1) * CHUNK + lane]
        u2 = w[(_U + 2) * CHUNK + lane]
        u3 = w[(_U + 3) * CHUNK + lane]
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
        cphi, sphi = w[_TC * CHUNK + lane], w[_TS * CHUNK + lane]
        cth, sth = w[(_TC + 1) * CHUNK + lane], w[(_TS + 1) * CHUNK + lane]
        cpsi, spsi = w[(_TC + 2) * CHUNK + lane], w[(_TS + 2) * CHUNK + lane]
        b0 = cpsi * sth * cphi + spsi * sphi
        b1 = spsi * sth * cphi - cpsi * sphi
        b2 = cth * cphi
        vx, vy, vz = w[s + 3 * CHUNK], w[s + 4 * CHUNK], w[s + 5 * CHUNK]
        rx = vx - w[_WIND * CHUNK + lane]
        ry = vy - w[(_WIND + 1) * CHUNK + lane]
        rz = vz - w[(_WIND + 2) * CHUNK + lane]
        speed = math.sqrt(rx * rx + ry * ry + rz * rz)
        acc = thrust / mass
        k3 = acc * b0 + (-c_x * rx * speed) / mass + w[_NOISE * CHUNK + lane]
        k4 = acc * b1 + (-c_y * ry * speed) / mass + w[(_NOISE + 1) * CHUNK + lane]
        k5 = acc * b2 + (-c_z * rz * speed) / mass + w[(_NOISE + 2) * CHUNK + lane] - g
        cg = cth if abs(cth) >= 1e-6 else math.copysign(1e-6, cth)
        tth = sth / cg
        p, q, r = w[s + 9 * CHUNK], w[s + 10 * CHUNK], w[s + 11 * CHUNK]
        k6 = p + sphi * tth * q + cphi * tth * r
        k7 = cphi * q - sphi * r
        k8 = (sphi * q + cphi * r) / cg
        h0, h1, h2 = j0 * p, j1 * q, j2 * r
        k9 = (-(q * h2 - r * h1) + m0) / j0 + w[(_NOISE + 3) * CHUNK + lane]
        k10 = (-(r * h0 - p * h2) + m1) / j1 + w[(_NOISE + 4) * CHUNK + lane]
        k11 = (-(p * h1 - q * h0) + m2) / j2 + w[(_NOISE + 5) * CHUNK + lane]
        k12 = -flow if (w[_SPRAY * CHUNK + lane] > 0.5 and w[s + 12 * CHUNK] > 0.0) else 0.0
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


@njit_inline
def _wind(w: FloatArray, m: int, c0: int, t_s: float, steady: FloatArray, turb: FloatArray, j: int,
          gust_exact: bool) -> None:  # pragma: no cover - numba
    """Wind rows of substep ``j`` at ``t_s``: steady + 1-cos gust + turbulence sample.

    Inputs from other arrays are read into locals first: LLVM cannot prove they do
    not alias the work buffer, and the loop only vectorises without such loads."""
    s0, s1, s2 = steady[0], steady[1], steady[2]
    for lane in range(m):
        tau_g = (t_s - w[_GSTART * CHUNK + lane]) / w[_GDUR * CHUNK + lane]
        d = TWO_PI * tau_g - w[_GPH * CHUNK + lane]
        z = d * d
        cph = w[(_GPH + 1) * CHUNK + lane] * _cos_small(z) - w[(_GPH + 2) * CHUNK + lane] * _sin_small(d, z)
        shape = 0.5 * (1.0 - cph) if (tau_g >= 0.0 and tau_g < 1.0) else 0.0
        w[_WIND * CHUNK + lane] = s0 + shape * w[_GAMP * CHUNK + lane] + turb[j, 0, c0 + lane]
        w[(_WIND + 1) * CHUNK + lane] = s1 + shape * w[(_GAMP + 1) * CHUNK + lane] + turb[j, 1, c0 + lane]
        w[(_WIND + 2) * CHUNK + lane] = s2 + shape * w[(_GAMP + 2) * CHUNK + lane] + turb[j, 2, c0 + lane]
    if gust_exact:
        for lane in range(m):
            if w[_GEXACT * CHUNK + lane] > 0.5:
                tau_g = (t_s - w[_GSTART * CHUNK + lane]) / w[_GDUR * CHUNK + lane]
                shape = 0.5 * (1.0 - math.cos(TWO_PI * tau_g)) if (tau_g >= 0.0 and tau_g < 1.0) else 0.0
                for a in range(3):
                    w[(_WIND + a) * CHUNK + lane] = (steady[a] + shape * w[(_GAMP + a) * CHUNK + lane]
                                                     + turb[j, a, c0 + lane])


@njit_inline
def _load(
    w: FloatArray, x: FloatArray, cmd: FloatArray, gust: FloatArray, noise: FloatArray, c0: int, m: int,
    t0_s: float, span_s: float, P: FloatArray,
) -> bool:  # pragma: no cover - numba
    """Lanes <- drones c0..c0+m-1; saturate the commands; base trig. True if a gust needs exact cos."""
    any_exact = False
    for lane in range(m):
        i = c0 + lane
        for a in range(17):
            w[a * CHUNK + lane] = x[i, a]
        w[_U * CHUNK + lane] = min(max(cmd[i, 0], P[14]), P[15])
        for a in range(3):
            w[(_U + 1 + a) * CHUNK + lane] = min(max(cmd[i, 1 + a], -P[16 + a]), P[16 + a])
        w[_SPRAY * CHUNK + lane] = 1.0 if cmd[i, 4] > 0.5 else 0.0
        for a in range(6):
            w[(_NOISE + a) * CHUNK + lane] = noise[i, a]
        for a in range(3):
            ang = x[i, 6 + a]
            w[(_BASE + a) * CHUNK + lane] = ang
            w[(_BC + a) * CHUNK + lane] = math.cos(ang)
            w[(_BS + a) * CHUNK + lane] = math.sin(ang)
            w[(_GAMP + a) * CHUNK + lane] = gust[i, 2 + a]
        start, dur = gust[i, 0], gust[i, 1]
        w[_GSTART * CHUNK + lane] = start
        w[_GDUR * CHUNK + lane] = dur
        ph = TWO_PI * ((t0_s - start) / dur) if math.isfinite(start) else 0.0
        w[_GPH * CHUNK + lane] = ph
        w[(_GPH + 1) * CHUNK + lane] = math.cos(ph)
        w[(_GPH + 2) * CHUNK + lane] = math.sin(ph)
        exact = TWO_PI * span_s / dur > TRIG_DELTA_MAX
        w[_GEXACT * CHUNK + lane] = 1.0 if exact else 0.0
        any_exact = any_exact or exact
    return any_exact


@njit_inline
def _ground(w: FloatArray, m: int, c0: int, landed: np.ndarray, contact_mps: FloatArray,
            P: FloatArray) -> None:  # pragma: no cover - numba
    """After a substep: motor states without lag, tank floor, landed drones kept, ground contact."""
    if P[12] <= 0.0:
        for a in range(4):
            for lane in range(m):
                w[(13 + a) * CHUNK + lane] = w[(_U + a) * CHUNK + lane]
    for lane in range(m):
        w[12 * CHUNK + lane] = max(w[12 * CHUNK + lane], 0.0)
    for lane in range(m):
        i = c0 + lane
        if landed[i]:
            for a in range(3):
                w[a * CHUNK + lane] = w[(_SAVE + a) * CHUNK + lane]
            w[8 * CHUNK + lane] = w[(_SAVE + 3) * CHUNK + lane]
            for a in (3, 4, 5, 6, 7, 9, 10, 11):
                w[a * CHUNK + lane] = 0.0
        elif w[2 * CHUNK + lane] < 0.0:
            vx, vy, vz = w[3 * CHUNK + lane], w[4 * CHUNK + lane], w[5 * CHUNK + lane]
            speed = math.sqrt(vx * vx + vy * vy + vz * vz)
            w[2 * CHUNK + lane] = 0.0
            if speed <= P[19]:
                landed[i] = True
                for a in (3, 4, 5, 6, 7, 9, 10, 11):
                    w[a * CHUNK + lane] = 0.0
            else:
                contact_mps[i] = max(contact_mps[i], speed)
                w[5 * CHUNK + lane] = max(w[5 * CHUNK + lane], 0.0)


@njit_inline
def _lift_off(w: FloatArray, m: int, c0: int, landed: np.ndarray, P: FloatArray) -> None:  # pragma: no cover
    """Before a substep: a landed drone lifts off when its thrust exceeds its weight; keep its pose."""
    for lane in range(m):
        i = c0 + lane
        if landed[i]:
            thrust = w[13 * CHUNK + lane] if P[12] > 0.0 else w[_U * CHUNK + lane]
            if thrust > (P[0] + max(w[12 * CHUNK + lane], 0.0) * P[1]) * P[13]:
                landed[i] = False
            else:
                for a in range(3):
                    w[(_SAVE + a) * CHUNK + lane] = w[a * CHUNK + lane]
                w[(_SAVE + 3) * CHUNK + lane] = w[8 * CHUNK + lane]


@njit
def advance(
    x: FloatArray, landed: np.ndarray, cmd: FloatArray, gust: FloatArray, steady: FloatArray, turb: FloatArray,
    noise: FloatArray, t0_s: float, dt_s: float, n_sub: int, P: FloatArray, contact_mps: FloatArray,
    work: FloatArray,
) -> int:  # pragma: no cover - numba
    """Advance ``x`` (n, 17) in place by ``n_sub`` RK4 substeps of ``dt_s`` from ``t0_s``.

    Returns -1 (and changes nothing) when a command row holds NaN or inf, else 0.

    ``cmd`` (n, 5) is held (saturated here), ``gust`` (n, 5) the current 1-cos gusts,
    ``steady`` (3,) the steady wind, ``turb`` (n_sub, 3, n) a turbulence velocity
    added to the wind at each substep (zeros without turbulence), ``noise`` (n, 6)
    [d_v, d_omega] of this period, ``work`` a buffer of ``WORK_SIZE`` floats;
    ``landed`` (n,) bool and ``contact_mps`` (n,) (largest non-landing contact
    speed) are updated in place. The wind of a substep is taken at its start.
    """
    n = x.shape[0]
    for i in range(n):
        for a in range(cmd.shape[1]):
            if not math.isfinite(cmd[i, a]):
                return -1
    half = 0.5 * dt_s
    sixth = dt_s / 6.0
    for c0 in range(0, n, CHUNK):
        m = min(CHUNK, n - c0)
        gust_exact = _load(work, x, cmd, gust, noise, c0, m, t0_s, n_sub * dt_s, P)
        for j in range(n_sub):
            _wind(work, m, c0, t0_s + j * dt_s, steady, turb, j, gust_exact)
            _lift_off(work, m, c0, landed, P)
            _trig_of(work, m, _X)
            _stage(work, m, P, _X, _A, half, 0)
            _trig_of(work, m, _A)
            _stage(work, m, P, _A, _B, half, 1)
            _trig_of(work, m, _B)
            _stage(work, m, P, _B, _A, dt_s, 1)
            _trig_of(work, m, _A)
            _stage(work, m, P, _A, _X, sixth, 2)
            _ground(work, m, c0, landed, contact_mps, P)
        for lane in range(m):
            i = c0 + lane
            for a in range(17):
                x[i, a] = work[a * CHUNK + lane]
            x[i, 8] = (x[i, 8] + math.pi) % TWO_PI - math.pi
    return 0

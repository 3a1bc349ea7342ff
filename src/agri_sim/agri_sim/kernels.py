"""numba kernel of the fleet dynamics: one call advances every drone by one control
period (``n_sub`` RK4 substeps with the command held), ground contact included.

The equations, layouts and ground rules are those of :mod:`agri_sim.dynamics` and
:mod:`agri_sim.reference` (the pure-numpy reference); the tests check that both
agree to 1e-12. Compiled with ``@njit(cache=True)``: the first call in a fresh
checkout compiles (about 20 s for these modules) and writes the machine code to
``__pycache__``; later processes load it in well under a second.
:class:`agri_sim.fleet.FleetSim` calls the kernels once at construction so no
step pays that cost.

How the cost per drone is kept down (issue #5):

- Structure of arrays, drones innermost: the state of up to ``CHUNK`` drones sits
  in one flat work buffer (:mod:`agri_sim.kernel_layout`), one row of ``CHUNK``
  lanes per quantity, so LLVM vectorises the loops over lanes (AVX2: 4 drones per
  instruction) without run-time alias checks.
- Per control step, once: load the state, saturate the held command, the exact
  sin/cos of the three Euler angles (the *base*) and of the 1-cos gust phase.
- Per substep: the wind rows (one vectorised pass), then the whole RK4 substep in
  one fused loop (:mod:`agri_sim.kernels_fused`: four derivatives, stage states and
  the RK4 sum in registers; the stage trig from the base by angle addition with
  short Taylor polynomials), then ground passes that only test flags. A substep in
  which a lane turned more than ``FAST_DELTA_MAX`` (0.1 rad) from its base is
  redone by the staged path (:mod:`agri_sim.kernels_staged`, exact for any rate).
  Which path ran depends only on the state, so results stay bit-identical run to
  run.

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
from agri_sim.kernel_layout import (
    CHUNK,
    FAST_DELTA_MAX,
    R_BASE,
    R_BC,
    R_BS,
    R_GAMP,
    R_GDUR,
    R_GEXACT,
    R_GPH,
    R_GSTART,
    R_NOISE,
    R_SAVE,
    R_SPRAY,
    R_U,
    R_WIND,
    R_Y,
    TRIG_DELTA_MAX,
    TWO_PI,
    WORK_SIZE,
    cos_small,
    sin_small,
)
from agri_sim.kernels_fused import fused_substep, fused_substep_lag
from agri_sim.kernels_staged import staged_substep

__all__ = ["CHUNK", "FAST_DELTA_MAX", "TRIG_DELTA_MAX", "WORK_SIZE", "advance", "hover_track", "new_work"]


def new_work() -> FloatArray:
    """A zeroed work buffer for :func:`advance` (allocate once, reuse every step)."""
    return np.zeros(WORK_SIZE)


@njit_inline
def _wind(w: FloatArray, m: int, c0: int, t_s: float, steady: FloatArray, turb: FloatArray, j: int,
          gust_exact: bool) -> None:  # pragma: no cover - numba
    """Wind rows of substep ``j`` at ``t_s``: steady + 1-cos gust + turbulence sample.

    Inputs from other arrays are read into locals first: LLVM cannot prove they do
    not alias the work buffer, and the loop only vectorises without such loads."""
    s0, s1, s2 = steady[0], steady[1], steady[2]
    for lane in range(m):
        tau_g = (t_s - w[R_GSTART * CHUNK + lane]) / w[R_GDUR * CHUNK + lane]
        d = TWO_PI * tau_g - w[R_GPH * CHUNK + lane]
        z = d * d
        cph = w[(R_GPH + 1) * CHUNK + lane] * cos_small(z) - w[(R_GPH + 2) * CHUNK + lane] * sin_small(d, z)
        shape = 0.5 * (1.0 - cph) if (tau_g >= 0.0 and tau_g < 1.0) else 0.0
        w[R_WIND * CHUNK + lane] = s0 + shape * w[R_GAMP * CHUNK + lane] + turb[j, 0, c0 + lane]
        w[(R_WIND + 1) * CHUNK + lane] = s1 + shape * w[(R_GAMP + 1) * CHUNK + lane] + turb[j, 1, c0 + lane]
        w[(R_WIND + 2) * CHUNK + lane] = s2 + shape * w[(R_GAMP + 2) * CHUNK + lane] + turb[j, 2, c0 + lane]
    if gust_exact:
        for lane in range(m):
            if w[R_GEXACT * CHUNK + lane] > 0.5:
                tau_g = (t_s - w[R_GSTART * CHUNK + lane]) / w[R_GDUR * CHUNK + lane]
                shape = 0.5 * (1.0 - math.cos(TWO_PI * tau_g)) if (tau_g >= 0.0 and tau_g < 1.0) else 0.0
                for a in range(3):
                    w[(R_WIND + a) * CHUNK + lane] = (steady[a] + shape * w[(R_GAMP + a) * CHUNK + lane]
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
        w[R_U * CHUNK + lane] = min(max(cmd[i, 0], P[14]), P[15])
        for a in range(3):
            w[(R_U + 1 + a) * CHUNK + lane] = min(max(cmd[i, 1 + a], -P[16 + a]), P[16 + a])
        w[R_SPRAY * CHUNK + lane] = 1.0 if cmd[i, 4] > 0.5 else 0.0
        for a in range(6):
            w[(R_NOISE + a) * CHUNK + lane] = noise[i, a]
        for a in range(3):
            ang = x[i, 6 + a]
            w[(R_BASE + a) * CHUNK + lane] = ang
            w[(R_BC + a) * CHUNK + lane] = math.cos(ang)
            w[(R_BS + a) * CHUNK + lane] = math.sin(ang)
            w[(R_GAMP + a) * CHUNK + lane] = gust[i, 2 + a]
        start, dur = gust[i, 0], gust[i, 1]
        w[R_GSTART * CHUNK + lane] = start
        w[R_GDUR * CHUNK + lane] = dur
        ph = TWO_PI * ((t0_s - start) / dur) if math.isfinite(start) else 0.0
        w[R_GPH * CHUNK + lane] = ph
        w[(R_GPH + 1) * CHUNK + lane] = math.cos(ph)
        w[(R_GPH + 2) * CHUNK + lane] = math.sin(ph)
        exact = TWO_PI * span_s / dur > TRIG_DELTA_MAX
        w[R_GEXACT * CHUNK + lane] = 1.0 if exact else 0.0
        any_exact = any_exact or exact
    return any_exact


@njit_inline
def _ground(w: FloatArray, m: int, c0: int, landed: np.ndarray, contact_mps: FloatArray,
            P: FloatArray) -> None:  # pragma: no cover - numba
    """After a substep: landed drones kept where they were, ground contact."""
    for lane in range(m):
        i = c0 + lane
        if landed[i]:
            for a in range(3):
                w[a * CHUNK + lane] = w[(R_SAVE + a) * CHUNK + lane]
            w[8 * CHUNK + lane] = w[(R_SAVE + 3) * CHUNK + lane]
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
            thrust = w[13 * CHUNK + lane] if P[12] > 0.0 else w[R_U * CHUNK + lane]
            if thrust > (P[0] + max(w[12 * CHUNK + lane], 0.0) * P[1]) * P[13]:
                landed[i] = False
            else:
                for a in range(3):
                    w[(R_SAVE + a) * CHUNK + lane] = w[a * CHUNK + lane]
                w[(R_SAVE + 3) * CHUNK + lane] = w[8 * CHUNK + lane]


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
    lag = P[12] > 0.0
    rows = 17 if lag else 13  # without lag the motor rows hold the command, set once below
    w = work
    for c0 in range(0, n, CHUNK):
        m = min(CHUNK, n - c0)
        gust_exact = _load(w, x, cmd, gust, noise, c0, m, t0_s, n_sub * dt_s, P)
        if not lag and n_sub > 0:
            for a in range(4):
                for lane in range(m):
                    w[(13 + a) * CHUNK + lane] = w[(R_U + a) * CHUNK + lane]
        any_landed = False
        for lane in range(m):
            any_landed = any_landed or landed[c0 + lane]
        for j in range(n_sub):
            _wind(w, m, c0, t0_s + j * dt_s, steady, turb, j, gust_exact)
            if any_landed:
                _lift_off(w, m, c0, landed, P)
            if lag:
                far, below = fused_substep_lag(w, m, P, dt_s)
            else:
                far, below = fused_substep(w, m, P, dt_s)
            if far > 0.0:
                staged_substep(w, m, P, dt_s)
            else:
                for a in range(rows):
                    for lane in range(m):
                        w[a * CHUNK + lane] = w[(R_Y + a) * CHUNK + lane]
            if any_landed or below > 0.0 or far > 0.0:
                _ground(w, m, c0, landed, contact_mps, P)
                any_landed = False
                for lane in range(m):
                    any_landed = any_landed or landed[c0 + lane]
        for lane in range(m):
            i = c0 + lane
            for a in range(17):
                x[i, a] = w[a * CHUNK + lane]
            x[i, 8] = (x[i, 8] + math.pi) % TWO_PI - math.pi
    return 0

"""Layout of the kernels' work buffer and their Taylor polynomials (shared by
:mod:`agri_sim.kernels`, :mod:`agri_sim.kernels_fused` and :mod:`agri_sim.kernels_staged`).

The work buffer is one flat float64 array of ``NW`` rows of ``CHUNK`` lanes (structure
of arrays, drones innermost): row ``r``, lane ``i`` is ``w[r * CHUNK + i]``. The rows
are a compile-time constant apart, so LLVM vectorises the loops over lanes without
run-time alias checks.
"""

from __future__ import annotations

import math

from agri_common.jit import jit_fast_inline as njit_inline

TWO_PI = 2.0 * math.pi
"""A full turn (rad)."""

CHUNK = 32
"""Drones per pass of the kernel (lanes of a work row)."""
TRIG_DELTA_MAX = 0.3
"""Largest angle increment (rad) from the base that :func:`sin_small` / :func:`cos_small` take
(the staged path and the gust phase)."""
FAST_DELTA_MAX = 0.1
"""Largest angle increment (rad) from the base that the fused path's :func:`sin_fast` /
:func:`cos_fast` take; a substep with a lane beyond it is redone by the staged path."""

# Rows of the work buffer (each CHUNK lanes long).
R_X = 0  # 17 rows: the state being integrated
R_A = 17  # 17 rows: RK4 stage state (ping), staged path
R_B = 34  # 17 rows: RK4 stage state (pong), staged path
R_ACC = 51  # 17 rows: k1 + 2 k2 + 2 k3, staged path
R_U = 68  # saturated thrust (N), moments (N m)
R_SPRAY = 72  # valve 0/1
R_NOISE = 73  # d_v (3), d_omega (3)
R_WIND = 79  # wind of the current substep (3)
R_BASE = 82  # base Euler angles (3)
R_BC = 85  # cos of the base angles (3)
R_BS = 88  # sin of the base angles (3)
R_TC = 91  # cos of the stage angles (3), staged path
R_TS = 94  # sin of the stage angles (3), staged path
R_GAMP = 97  # gust amplitude (3)
R_GPH = 100  # gust base phase (rad), its cos, its sin
R_GSTART = 103
R_GDUR = 104
R_GEXACT = 105  # 1: this lane's gust phase moves too fast for the polynomials
R_SAVE = 106  # landed drones: x, y, z, yaw before the substep
R_Y = 110  # 17 rows: the fused path's result of a substep
NW = 127
WORK_SIZE = NW * CHUNK
"""Length of the flat float64 work buffer the kernels need."""

# Taylor coefficients of sin(d) / d and cos(d) in z = d^2.
_S3, _S5, _S7, _S9, _S11, _S13 = (-1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362880.0, -1.0 / 39916800.0,
                                  1.0 / 6227020800.0)
_C2, _C4, _C6, _C8, _C10, _C12, _C14 = (-0.5, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0, -1.0 / 3628800.0,
                                        1.0 / 479001600.0, -1.0 / 87178291200.0)


@njit_inline
def sin_small(d: float, z: float) -> float:  # pragma: no cover - numba
    """sin(d) to d^13 (z = d^2): truncation below 1e-20 for |d| <= TRIG_DELTA_MAX."""
    return d + d * z * (_S3 + z * (_S5 + z * (_S7 + z * (_S9 + z * (_S11 + z * _S13)))))


@njit_inline
def cos_small(z: float) -> float:  # pragma: no cover - numba
    """cos(d) to d^14 (z = d^2): truncation below 1e-20 for |d| <= TRIG_DELTA_MAX."""
    return 1.0 + z * (_C2 + z * (_C4 + z * (_C6 + z * (_C8 + z * (_C10 + z * (_C12 + z * _C14))))))


@njit_inline
def sin_fast(d: float, z: float) -> float:  # pragma: no cover - numba
    """sin(d) to d^9: truncation d^11 / 11! <= 2.6e-19 for |d| <= FAST_DELTA_MAX."""
    return d + d * z * (_S3 + z * (_S5 + z * (_S7 + z * _S9)))


@njit_inline
def cos_fast(z: float) -> float:  # pragma: no cover - numba
    """cos(d) to d^10: truncation d^12 / 12! <= 2.1e-21 for |d| <= FAST_DELTA_MAX."""
    return 1.0 + z * (_C2 + z * (_C4 + z * (_C6 + z * (_C8 + z * _C10))))

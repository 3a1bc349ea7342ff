"""numba kernels of the fan-out's assembly of the whole-mission arrays: the yaw and its
rate, the leader's unwrapped yaw and the detour and valve masks, each one pass instead of
numpy's several (concatenations, complex exponentials, full-size temporaries)."""

# ruff: noqa: PLR0917  (numba kernels take positional arguments only)
from __future__ import annotations

import math

from agri_common.jit import jit
from agri_common.types import BoolArray, FloatArray
from agri_formation.diff_kernels import gradient_kernel


@jit
def yaw_kernel(yaw_mid: FloatArray, n_pre: int, n_post: int, t: FloatArray, yaw: FloatArray,
               rate: FloatArray) -> None:
    """The mission's yaw: ``yaw_mid`` (unwrapped) held before and after it (``n_pre``, ``n_post``
    samples), its rate ``np.gradient`` over ``t`` (zero for <= 2 samples), and ``yaw`` wrapped
    into [-pi, pi] (``y - 2 pi round(y / 2 pi)`` where it is outside; within 1 ulp of
    ``np.angle(np.exp(1j y))``)."""
    m = yaw_mid.shape[0]
    for k in range(n_pre):
        yaw[k] = yaw_mid[0]
    for k in range(m):
        yaw[n_pre + k] = yaw_mid[k]
    for k in range(n_post):
        yaw[n_pre + m + k] = yaw_mid[m - 1]
    if t.shape[0] > 2:
        gradient_kernel(yaw, t, rate)
    else:
        rate[:] = 0.0
    two_pi = 2.0 * math.pi
    for k in range(yaw.shape[0]):
        y = yaw[k]
        if y > math.pi or y < -math.pi:
            y -= two_pi * math.floor(y / two_pi + 0.5)
            yaw[k] = min(max(y, -math.pi), math.pi)


@jit
def unwrap_kernel(p: FloatArray, out: FloatArray) -> bool:
    """``out = np.unwrap(p)`` where no step of ``p`` is as large as pi (then np.unwrap corrects
    nothing: ``out = p``); False (``out`` unset) otherwise."""
    for k in range(1, p.shape[0]):
        if not abs(p[k] - p[k - 1]) < math.pi:
            return False
    for k in range(p.shape[0]):
        out[k] = p[k]
    return True


@jit
def masks_kernel(lateral: FloatArray, offsets: FloatArray, tol: float, spray_mid: BoolArray, n_pre: int,
                 detour: BoolArray, spray: BoolArray) -> bool:
    """``detour`` (n, T): the formation part's samples (from ``n_pre``) whose lateral coordinate
    is more than ``tol`` off its lane, False elsewhere; ``spray`` (n, T) the base valve
    ``spray_mid`` there, off elsewhere. Returns whether some detouring sample sprays."""
    n, m = lateral.shape
    any_on = False
    for i in range(n):
        for k in range(detour.shape[1]):
            detour[i, k] = False
            spray[i, k] = False
        for k in range(m):
            d = abs(lateral[i, k] - offsets[i]) > tol
            detour[i, n_pre + k] = d
            spray[i, n_pre + k] = spray_mid[i, k]
            any_on |= d and spray_mid[i, k]
    return any_on

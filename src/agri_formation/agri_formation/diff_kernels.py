"""numba kernels of the time law's finite differences: the drones' speed and acceleration
where they move relative to the leader (:func:`agri_formation.timelaw.kinematics`) and the
references' velocity and acceleration (:func:`agri_formation.timelaw.derivatives`).

Each computes ``np.gradient``'s formulas (uniform and non-uniform spacing, first-order
edges) in numpy's order of operations, and ``np.linalg.norm`` of 2-vectors as
``sqrt(x*x + y*y)``: the results are those of the numpy forms exactly, except that the
kinematics take the constant-step formula where the steps differ by <= 1e-9 of the first
(:func:`_nearly_uniform`: the retimed samples ``k dt``), as the references' derivatives do
(equal to the general formula to rounding: positions change by < 1e-7 m on the paper's fields). IEEE arithmetic
(:func:`agri_common.jit.jit`); cached, compiled at build time through
:func:`agri_formation.fanout.warm_up`.
"""

# ruff: noqa: PLR0917  (numba kernels take positional arguments only)
from __future__ import annotations

import math

import numpy as np

from agri_common.jit import jit
from agri_common.types import BoolArray, FloatArray

KINEMATICS_PAD = 3
"""Samples each stretch where a drone moves relative to the leader is padded by."""


@jit
def _uniform(t: FloatArray, lo: int, hi: int) -> bool:
    """Whether the spacing of ``t[lo:hi]`` is constant (``np.gradient``'s test)."""
    d0 = t[lo + 1] - t[lo]
    for k in range(lo + 1, hi - 1):  # noqa: SIM110 (a numba loop)
        if t[k + 1] - t[k] != d0:
            return False
    return True


@jit
def _nearly_uniform(t: FloatArray, lo: int, hi: int) -> bool:
    """Whether the spacing of ``t[lo:hi]`` is constant to within ``1e-9`` of its first step
    (the fan-out's retimed samples ``k dt``, whose steps differ in the last bits only);
    :func:`agri_formation.timelaw.derivatives`'s test."""
    d0 = t[lo + 1] - t[lo]
    for k in range(lo + 1, hi - 1):  # noqa: SIM110 (a numba loop)
        if abs(t[k + 1] - t[k] - d0) > 1e-9 * d0:
            return False
    return True


@jit
def _diff_row(f: FloatArray, t: FloatArray, uni: bool, dxu: float, out: FloatArray) -> None:
    """``np.gradient(f, t)`` (or with the constant spacing ``dxu`` when ``uni``) into ``out``."""
    m = f.shape[0]
    if uni:
        two = 2.0 * dxu
        for k in range(1, m - 1):
            out[k] = (f[k + 1] - f[k - 1]) / two
        out[0] = (f[1] - f[0]) / dxu
        out[m - 1] = (f[m - 1] - f[m - 2]) / dxu
        return
    for k in range(1, m - 1):
        dx1 = t[k] - t[k - 1]
        dx2 = t[k + 1] - t[k]
        out[k] = (-dx2 / (dx1 * (dx1 + dx2))) * f[k - 1] + ((dx2 - dx1) / (dx1 * dx2)) * f[k] + (
            dx1 / (dx2 * (dx1 + dx2))) * f[k + 1]
    out[0] = (f[1] - f[0]) / (t[1] - t[0])
    out[m - 1] = (f[m - 1] - f[m - 2]) / (t[m - 1] - t[m - 2])


@jit
def _coefficients(t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``np.gradient``'s non-uniform interior coefficients of the samples ``t`` (computed as
    numpy computes its ``a``, ``b``, ``c`` arrays, once for every row differenced on ``t``)."""
    m = t.shape[0]
    ca, cb, cc = np.zeros(m), np.zeros(m), np.zeros(m)
    for k in range(1, m - 1):
        dx1 = t[k] - t[k - 1]
        dx2 = t[k + 1] - t[k]
        ca[k] = -dx2 / (dx1 * (dx1 + dx2))
        cb[k] = (dx2 - dx1) / (dx1 * dx2)
        cc[k] = dx1 / (dx2 * (dx1 + dx2))
    return ca, cb, cc


@jit
def _no_coefficients() -> tuple[FloatArray, FloatArray, FloatArray]:
    """Placeholders for :func:`_diff_coef` on uniform samples (which never reads them)."""
    z = np.zeros(0)
    return z, z, z


@jit
def _diff_coef(f: FloatArray, t: FloatArray, uni: bool, dxu: float, ca: FloatArray, cb: FloatArray,
               cc: FloatArray, out: FloatArray) -> None:
    """:func:`_diff_row` with the non-uniform coefficients given (:func:`_coefficients`)."""
    m = f.shape[0]
    if uni:
        _diff_row(f, t, uni, dxu, out)
        return
    for k in range(1, m - 1):
        out[k] = ca[k] * f[k - 1] + cb[k] * f[k] + cc[k] * f[k + 1]
    out[0] = (f[1] - f[0]) / (t[1] - t[0])
    out[m - 1] = (f[m - 1] - f[m - 2]) / (t[m - 1] - t[m - 2])


@jit
def kinematics_kernel(
    t: FloatArray, positions: FloatArray, leader: FloatArray, speed: FloatArray, acc: FloatArray,
    moving: BoolArray, changing: BoolArray, given: bool,
) -> None:
    """:func:`agri_formation.timelaw.kinematics` into ``speed``, ``acc``, ``moving`` (N,). With
    ``given``, ``changing[k]`` says where some drone's offset from the leader may change
    between samples k and k + 1 (else it is found from the positions)."""
    big_n = positions.shape[1]
    vx, vy = np.empty(big_n), np.empty(big_n)
    uni = _nearly_uniform(t, 0, big_n)
    ca, cb, cc = _coefficients(t) if not uni else _no_coefficients()
    _diff_coef(leader[:, 0].copy(), t, uni, t[1] - t[0], ca, cb, cc, vx)
    _diff_coef(leader[:, 1].copy(), t, uni, t[1] - t[0], ca, cb, cc, vy)
    for k in range(big_n):
        speed[k] = math.sqrt(vx[k] * vx[k] + vy[k] * vy[k])
        acc[k] = 0.0
        moving[k] = False
    _moving_windows(t, positions, leader, speed, acc, moving, changing, given)


@jit
def moving_kinematics_kernel(
    t: FloatArray, s: FloatArray, leader: FloatArray, axis: FloatArray, z: FloatArray, speed: FloatArray,
    acc: FloatArray, moving: BoolArray, changing: BoolArray, leader_speed: bool,
) -> None:
    """:func:`kinematics_kernel` (``given``) of the drones at ``(leader + s axis, z)`` (lateral
    coordinates ``s`` (n, N), axes ``axis`` (N, 2), heights ``z``: the positions that
    :func:`agri_formation.kernels.positions_kernel` computes, formed here on its windows only)
    where some drone moves relative to the leader: there ``speed``, ``acc`` and ``moving`` are
    its values exactly (the same windows and arithmetic); outside the windows ``moving`` is False,
    ``acc`` 0 and ``speed`` the leader's with ``leader_speed`` (then all of it is
    :func:`kinematics_kernel`'s), else 0 (the time law's refinement reads both only where
    ``moving``)."""
    n, big_n = s.shape[0], t.shape[0]
    pad = KINEMATICS_PAD
    mask = np.zeros(big_n, dtype=np.bool_)
    vx, vy = np.zeros(big_n if leader_speed else 0), np.zeros(big_n if leader_speed else 0)
    if leader_speed:
        uni = _nearly_uniform(t, 0, big_n)
        ca, cb, cc = _coefficients(t) if not uni else _no_coefficients()
        _diff_coef(leader[:, 0].copy(), t, uni, t[1] - t[0], ca, cb, cc, vx)
        _diff_coef(leader[:, 1].copy(), t, uni, t[1] - t[0], ca, cb, cc, vy)
    for k in range(big_n):
        speed[k] = math.sqrt(vx[k] * vx[k] + vy[k] * vy[k]) if leader_speed else 0.0
        acc[k] = 0.0
        moving[k] = False
    for k in range(big_n - 1):
        if changing[k]:
            for j in range(max(k - pad, 0), min(k + pad + 1, big_n)):
                mask[j] = True
    a = 0
    while a < big_n:
        if not mask[a]:
            a += 1
            continue
        b = a
        while b < big_n and mask[b]:
            b += 1
        lo, hi = max(a - pad, 0), min(b + pad, big_n)
        if hi - lo > 1:
            w = hi - lo
            pw = np.empty((n, w, 3))
            for i in range(n):
                for k in range(w):
                    pw[i, k, 0] = leader[lo + k, 0] + s[i, lo + k] * axis[lo + k, 0]
                    pw[i, k, 1] = leader[lo + k, 1] + s[i, lo + k] * axis[lo + k, 1]
                    pw[i, k, 2] = z[lo + k]
            _window_kinematics(t[lo:hi], pw, leader[lo:hi], 0, w, a - lo, b - lo, speed[lo:hi], acc[lo:hi],
                               moving[lo:hi])
        else:
            for k in range(a, b):
                speed[k] = 0.0
        a = b


@jit
def _moving_windows(
    t: FloatArray, positions: FloatArray, leader: FloatArray, speed: FloatArray, acc: FloatArray,
    moving: BoolArray, changing: BoolArray, given: bool,
) -> None:
    """The padded stretches of :func:`kinematics_kernel` where a drone's offset from the leader
    changes (``changing``, or found from the positions unless ``given``), differenced per drone."""
    n, big_n = positions.shape[0], positions.shape[1]
    pad = KINEMATICS_PAD
    mask = np.zeros(big_n, dtype=np.bool_)
    for k in range(big_n - 1):
        change = changing[k] if given else False
        lx0, ly0, lx1, ly1 = leader[k, 0], leader[k, 1], leader[k + 1, 0], leader[k + 1, 1]
        for i in range(0 if given else n):
            if positions[i, k + 1, 0] - lx1 != positions[i, k, 0] - lx0 or (
                    positions[i, k + 1, 1] - ly1 != positions[i, k, 1] - ly0):
                change = True
                break
        if change:
            for j in range(max(k - pad, 0), min(k + pad + 1, big_n)):
                mask[j] = True
    a = 0
    while a < big_n:
        if not mask[a]:
            a += 1
            continue
        b = a
        while b < big_n and mask[b]:
            b += 1
        lo, hi = max(a - pad, 0), min(b + pad, big_n)
        if hi - lo > 1:
            _window_kinematics(t, positions, leader, lo, hi, a, b, speed, acc, moving)
        else:
            for k in range(a, b):
                speed[k] = 0.0
        a = b


@jit
def _window_kinematics(
    t: FloatArray, positions: FloatArray, leader: FloatArray, lo: int, hi: int, a: int, b: int,
    speed: FloatArray, acc: FloatArray, moving: BoolArray,
) -> None:
    """One padded stretch ``[lo, hi)`` of :func:`kinematics_kernel`; writes ``[a, b)``."""
    n, width = positions.shape[0], hi - lo
    tw = t[lo:hi]
    uni = _nearly_uniform(tw, 0, width)
    dxu = tw[1] - tw[0]
    ca, cb, cc = _coefficients(tw) if not uni else _no_coefficients()
    f, rel_v = np.empty(width), np.empty(width)
    vx, vy, gx, gy = np.empty(width), np.empty(width), np.empty(width), np.empty(width)
    for k in range(a, b):
        speed[k] = 0.0
        acc[k] = 0.0
    for i in range(n):
        for c in range(2):
            v, g = (vx, gx) if c == 0 else (vy, gy)
            for k in range(width):
                f[k] = positions[i, lo + k, c]
            _diff_coef(f, tw, uni, dxu, ca, cb, cc, v)
            _diff_coef(v, tw, uni, dxu, ca, cb, cc, g)
            for k in range(width):
                f[k] = positions[i, lo + k, c] - leader[lo + k, c]
            _diff_coef(f, tw, uni, dxu, ca, cb, cc, rel_v)
            for k in range(a - lo, b - lo):
                if abs(rel_v[k]) > 1e-9:
                    moving[lo + k] = True
        for k in range(a - lo, b - lo):
            speed[lo + k] = max(speed[lo + k], math.sqrt(vx[k] * vx[k] + vy[k] * vy[k]))
            acc[lo + k] = max(acc[lo + k], math.sqrt(gx[k] * gx[k] + gy[k] * gy[k]))


@jit
def derivatives_kernel(t: FloatArray, positions: FloatArray, step: float, vel: FloatArray, acc: FloatArray) -> None:
    """``np.gradient`` twice along the samples of (n, N, 3) positions: with the constant
    ``step`` when it is > 0 (numpy's scalar-spacing formula), else over the times ``t``."""
    n, big_n = positions.shape[0], positions.shape[1]
    uni = step > 0.0 or _uniform(t, 0, big_n)
    dxu = step if step > 0.0 else t[1] - t[0]
    if uni:  # each drone's (N, 3) samples as one contiguous row: the same formula per element
        two = 2.0 * dxu
        e = 3 * big_n
        for i in range(n):
            p, v, g = positions[i].reshape(e), vel[i].reshape(e), acc[i].reshape(e)
            for q in range(3, e - 3):
                v[q] = (p[q + 3] - p[q - 3]) / two
            for c in range(3):
                v[c] = (p[3 + c] - p[c]) / dxu
                v[e - 3 + c] = (p[e - 3 + c] - p[e - 6 + c]) / dxu
            for q in range(3, e - 3):
                g[q] = (v[q + 3] - v[q - 3]) / two
            for c in range(3):
                g[c] = (v[3 + c] - v[c]) / dxu
                g[e - 3 + c] = (v[e - 3 + c] - v[e - 6 + c]) / dxu
        return
    f = np.empty(big_n)
    v = np.empty(big_n)
    g = np.empty(big_n)
    for i in range(n):
        for c in range(3):
            for k in range(big_n):
                f[k] = positions[i, k, c]
            _diff_row(f, t, uni, dxu, v)
            _diff_row(v, t, uni, dxu, g)
            for k in range(big_n):
                vel[i, k, c] = v[k]
                acc[i, k, c] = g[k]


@jit
def gradient_kernel(f: FloatArray, t: FloatArray, out: FloatArray) -> None:
    """``np.gradient(f, t)`` of one row (>= 2 samples) into ``out``."""
    uni = _uniform(t, 0, t.shape[0])
    _diff_row(f, t, uni, t[1] - t[0], out)

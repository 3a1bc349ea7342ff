"""numba kernels of the fan-out's geometry and time law (keep-out chords, detour sweeps,
finite differences).

Each kernel computes exactly what the numpy formulation it replaces computed, in the
same order of operations (IEEE arithmetic, :func:`agri_common.jit.jit`), so the plans
are bit-identical to those of the numpy code: ``np.gradient``'s formulas (uniform and
non-uniform spacing, first-order edges), ``np.linalg.norm`` of 2- and 3-vectors as
``sqrt(x*x + y*y (+ z*z))``. The bumps of the detour envelopes are
:func:`agri_formation.lateral._bump_max` itself (``jit_fast``), called from the sweep
kernel. The kernels only visit the samples where something can happen (the cross
lines that meet a keep-out, the stretches where a drone moves relative to the
leader); everywhere else the lanes are the offsets exactly.

All kernels are cached (``cache=True``); :func:`agri_formation.fanout.warm_up`
compiles them at build time (``tools/warm_numba_caches.py``).
"""

# ruff: noqa: PLR0917  (numba kernels take positional arguments only)
from __future__ import annotations

import math

import numpy as np

from agri_common.jit import jit
from agri_common.types import BoolArray, FloatArray, IntArray
from agri_formation.lateral import _bump_max

KINEMATICS_PAD = 3
"""Samples each stretch where a drone moves relative to the leader is padded by."""


@jit
def keepout_chords_kernel(
    origin: FloatArray, axis: FloatArray, centers: FloatArray, radii: FloatArray, c: FloatArray, h: FloatArray,
    w: FloatArray,
) -> None:
    """:func:`agri_formation.lateral.keepout_chords` into ``c``, ``h``, ``w`` (N, K)."""
    for k in range(origin.shape[0]):
        ax, ay = axis[k, 0], axis[k, 1]
        for j in range(centers.shape[0]):
            rx = centers[j, 0] - origin[k, 0]
            ry = centers[j, 1] - origin[k, 1]
            c[k, j] = rx * ax + ry * ay
            wj = rx * ay - ry * ax
            w[k, j] = wj
            h2 = radii[j] * radii[j] - wj * wj
            h[k, j] = math.sqrt(h2) if h2 > 0.0 else np.nan


@jit
def inside_runs_kernel(a: FloatArray, b: FloatArray, h: FloatArray, offsets: FloatArray, tol: float) -> IntArray:
    """Half-open runs (start, stop) of the cross lines on which keep-out ``k`` (the columns
    of ``a``, ``b``, ``h``) has some lane strictly inside its chord, as rows (k, start, stop)."""
    n_lines, n_k = h.shape
    lo_off, hi_off = np.min(offsets), np.max(offsets)
    hit = np.zeros((n_k, n_lines + 1), dtype=np.bool_)
    for j in range(n_lines):
        for k in range(n_k):
            lo, hi = a[j, k] + tol, b[j, k] - tol
            if h[j, k] == h[j, k] and hi > lo_off and lo < hi_off:  # not NaN, and the chord meets the lanes' span
                for i in range(offsets.shape[0]):
                    if offsets[i] > lo and offsets[i] < hi:
                        hit[k, j] = True
                        break
    count = 0
    for k in range(n_k):
        for j in range(n_lines):
            if hit[k, j] and (j == 0 or not hit[k, j - 1]):
                count += 1
    out = np.empty((count, 3), dtype=np.int64)
    m = 0
    for k in range(n_k):
        start = -1
        for j in range(n_lines + 1):
            if hit[k, j] and start < 0:
                start = j
            elif not hit[k, j] and start >= 0:
                out[m, 0], out[m, 1], out[m, 2] = k, start, j
                m += 1
                start = -1
    return out


@jit
def _widths(r: float, slope: float, min_width: float, max_curvature: float) -> float:
    """:func:`agri_formation.lateral.bump_half_width` of one bump."""
    return max(max(min_width, r * 1.5 / slope), math.sqrt(6.0 * r / max_curvature))  # noqa: PLW3301 (numpy's order)


@jit
def envelope_kernel(
    r: FloatArray, coord: FloatArray, slope: float, min_width: float, max_curvature: float, out: FloatArray
) -> None:
    """:func:`agri_formation.lateral.envelope` of ``r`` into ``out`` (zeroed here)."""
    n = r.shape[0]
    out[:] = 0.0
    m = 0
    for k in range(n):
        if r[k] > 0.0:
            m += 1
    if m == 0:
        return
    cols = np.empty(m, dtype=np.int64)
    rs = np.empty(m)
    ws = np.empty(m)
    m = 0
    for k in range(n):
        if r[k] > 0.0:
            cols[m] = k
            rs[m] = r[k]
            ws[m] = _widths(r[k], slope, min_width, max_curvature)
            m += 1
    _bump_max(coord, cols, rs, ws, out)
    for t in range(m):
        out[cols[t]] = max(out[cols[t]], rs[t])


@jit
def sweeps_kernel(
    lower: FloatArray, upper: FloatArray, coord: FloatArray, offsets: FloatArray, spacing_min_m: float,
    slope: float, min_width: float, max_curvature: float, result: FloatArray,
) -> None:
    """:func:`agri_formation.deform._sweeps` of one stretch into ``result`` (n, M)."""
    n, m = lower.shape
    up = np.zeros((n, m))
    down = np.zeros((n, m))
    r = np.empty(m)
    for i in range(n):
        for k in range(m):
            req = lower[i, k] if i == 0 else max(lower[i, k], offsets[i - 1] + up[i - 1, k] + spacing_min_m)
            r[k] = max(req - offsets[i], 0.0) if math.isfinite(req) else 0.0
        envelope_kernel(r, coord, slope, min_width, max_curvature, up[i])
    for i in range(n - 1, -1, -1):
        for k in range(m):
            req = upper[i, k] if i == n - 1 else min(upper[i, k], offsets[i + 1] - down[i + 1, k] - spacing_min_m)
            r[k] = max(offsets[i] - req, 0.0) if math.isfinite(req) else 0.0
        envelope_kernel(r, coord, slope, min_width, max_curvature, down[i])
    for i in range(n):
        for k in range(m):
            result[i, k] = offsets[i] + up[i, k] - down[i, k]


@jit
def _uniform(t: FloatArray, lo: int, hi: int) -> bool:
    """Whether the spacing of ``t[lo:hi]`` is constant (``np.gradient``'s test)."""
    d0 = t[lo + 1] - t[lo]
    for k in range(lo + 1, hi - 1):  # noqa: SIM110 (a numba loop)
        if t[k + 1] - t[k] != d0:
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
    moving: BoolArray,
) -> None:
    """:func:`agri_formation.timelaw.kinematics` into ``speed``, ``acc``, ``moving`` (N,)."""
    n, big_n = positions.shape[0], positions.shape[1]
    pad = KINEMATICS_PAD
    vx, vy = np.empty(big_n), np.empty(big_n)
    uni = _uniform(t, 0, big_n)
    ca, cb, cc = _coefficients(t)
    _diff_coef(leader[:, 0].copy(), t, uni, t[1] - t[0], ca, cb, cc, vx)
    _diff_coef(leader[:, 1].copy(), t, uni, t[1] - t[0], ca, cb, cc, vy)
    for k in range(big_n):
        speed[k] = math.sqrt(vx[k] * vx[k] + vy[k] * vy[k])
        acc[k] = 0.0
        moving[k] = False
    mask = np.zeros(big_n, dtype=np.bool_)
    for k in range(big_n - 1):
        changing = False
        lx0, ly0, lx1, ly1 = leader[k, 0], leader[k, 1], leader[k + 1, 0], leader[k + 1, 1]
        for i in range(n):
            if positions[i, k + 1, 0] - lx1 != positions[i, k, 0] - lx0 or (
                    positions[i, k + 1, 1] - ly1 != positions[i, k, 1] - ly0):
                changing = True
                break
        if changing:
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
    uni = _uniform(tw, 0, width)
    dxu = tw[1] - tw[0]
    ca, cb, cc = _coefficients(tw)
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
def _solve_line(offsets: FloatArray, lower: FloatArray, upper: FloatArray, d: float, s: FloatArray) -> None:
    """:func:`agri_formation.deform.solve_line` into ``s``."""
    n = offsets.shape[0]
    up = offsets.copy()
    down = offsets.copy()
    for i in range(n):
        up[i] = max(offsets[i], lower[i], up[i - 1] + d if i else -np.inf)
    for i in range(n - 1, -1, -1):
        down[i] = min(offsets[i], upper[i], down[i + 1] - d if i < n - 1 else np.inf)
    for i in range(n):
        s[i] = up[i] + down[i] - offsets[i]


@jit
def best_split_kernel(
    offsets: FloatArray, idx: IntArray, a_k: float, b_k: float, lo_f: float, hi_f: float, chords: FloatArray,
    blocked: BoolArray, d: float, clear_weight: float,
) -> int:
    """The split of :func:`agri_formation.deform.lateral_bounds`: the blocked drones ``idx[:m]``
    pass below the chord ``[a_k, b_k]``, the others above; the feasible split that moves
    the lanes least (clear lanes weighted), else the one that moves them least at all."""
    n = offsets.shape[0]
    lo_b, up_b, s = np.empty(n), np.empty(n), np.empty(n)
    best_cost, best_split = np.inf, 0
    fallback_cost, fallback_split = np.inf, 0
    for m in range(idx.shape[0] + 1):
        lo_b[:] = -np.inf
        up_b[:] = np.inf
        for t in range(idx.shape[0]):
            if t < m:
                up_b[idx[t]] = a_k
            else:
                lo_b[idx[t]] = b_k
        _solve_line(offsets, lo_b, up_b, d, s)
        cost = 0.0
        moved = 0.0
        for i in range(n):
            if s[i] < lo_f - 1e-9 or s[i] > hi_f + 1e-9:
                cost = np.inf
            if i > 0 and s[i] - s[i - 1] < d - 1e-9:
                cost = np.inf
            for j in range(chords.shape[0]):
                if s[i] > chords[j, 0] + 1e-9 and s[i] < chords[j, 1] - 1e-9:
                    cost = np.inf
        if cost == 0.0:
            for i in range(n):
                mv = abs(s[i] - offsets[i])
                cost += mv if blocked[i] else clear_weight * mv
        for i in range(n):
            moved += abs(s[i] - offsets[i])
        if cost < best_cost:
            best_cost, best_split = cost, m
        if moved < fallback_cost:
            fallback_cost, fallback_split = moved, m
    return best_split if math.isfinite(best_cost) else fallback_split


@jit
def interp_rows_kernel(x: FloatArray, xp: FloatArray, fps: FloatArray, out: FloatArray, idx: IntArray) -> None:
    """``out[r] = np.interp(x, xp, fps[r])`` for every row r of ``fps`` (numpy's formula,
    NaN fallbacks included), sharing one search, and
    ``idx = clip(searchsorted(xp, x, 'right') - 1, 0, len(xp) - 1)``. ``x`` is searched
    from the last position (a pointer walk when it is sorted)."""
    n, rows = xp.shape[0], fps.shape[0]
    j = 0
    for i in range(x.shape[0]):
        xv = x[i]
        if j > 0 and xv < xp[j]:
            j = max(np.searchsorted(xp, xv, side="right") - 1, 0)
        while j + 1 < n and xp[j + 1] <= xv:
            j += 1
        idx[i] = j if xv >= xp[0] else 0
        if xv < xp[0]:
            for r in range(rows):
                out[r, i] = fps[r, 0]
        elif xv >= xp[n - 1]:
            for r in range(rows):
                out[r, i] = fps[r, n - 1]
        elif xv == xp[j]:
            for r in range(rows):
                out[r, i] = fps[r, j]
        else:
            dx = xp[j + 1] - xp[j]
            for r in range(rows):
                f0, f1 = fps[r, j], fps[r, j + 1]
                slope = (f1 - f0) / dx
                v = slope * (xv - xp[j]) + f0
                if math.isnan(v):
                    v = slope * (xv - xp[j + 1]) + f1
                    if math.isnan(v) and f0 == f1:
                        v = f0
                out[r, i] = v


@jit
def arclength_kernel(xy: FloatArray, out: FloatArray) -> None:
    """:func:`agri_formation.lateral.arclength_m` into ``out``: ``cumsum`` of ``sqrt(dx*dx + dy*dy)``."""
    out[0] = 0.0
    for k in range(1, xy.shape[0]):
        dx = xy[k, 0] - xy[k - 1, 0]
        dy = xy[k, 1] - xy[k - 1, 1]
        out[k] = out[k - 1] + math.sqrt(dx * dx + dy * dy)

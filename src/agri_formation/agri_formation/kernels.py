"""numba kernels of the fan-out's geometry and time law (keep-out chords, detour sweeps,
the split of a blocked formation, resampling; the finite differences are in
:mod:`agri_formation.diff_kernels`).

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
def _lerp(xv: float, x0: float, x1: float, f0: float, f1: float) -> float:
    """``np.interp``'s value between two samples: ``slope (x - x0) + f0``, and its NaN fallbacks."""
    slope = (f1 - f0) / (x1 - x0)
    v = slope * (xv - x0) + f0
    if math.isnan(v):
        v = slope * (xv - x1) + f1
        if math.isnan(v) and f0 == f1:
            v = f0
    return v


@jit
def _interp_at(xv: float, xp: FloatArray, fp: FloatArray, j: int) -> float:
    """``np.interp(xv, xp, fp)`` with ``j`` the last sample ``xp[j] <= xv`` (clipped)."""
    n = xp.shape[0]
    if xv < xp[0]:
        return float(fp[0])
    if xv >= xp[n - 1]:
        return float(fp[n - 1])
    if xv == xp[j]:
        return float(fp[j])
    return _lerp(xv, xp[j], xp[j + 1], fp[j], fp[j + 1])


@jit
def _walk(xp: FloatArray, xv: float, j: int) -> int:
    """The last ``j`` with ``xp[j] <= xv`` (0 when none), searched from ``j`` (a pointer walk
    when the queries are sorted)."""
    n = xp.shape[0]
    if j > 0 and xv < xp[j]:
        j = max(int(np.searchsorted(xp, xv, side="right")) - 1, 0)
    while j + 1 < n and xp[j + 1] <= xv:
        j += 1
    return j


@jit
def retime_kernel(
    tau: FloatArray, sigma: FloatArray, dt: float, xy: FloatArray, z: FloatArray, yaw: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, IntArray]:
    """:func:`agri_formation.timelaw.retime`'s arithmetic in numpy's order: the stretched clock
    ``t = cumsum(0.5 (sigma[1:] + sigma[:-1]) diff(tau))`` (from 0), ``m = max(ceil(t[-1] / dt
    - 1e-9), 1)`` steps, the grid ``k dt``, its leader times
    ``tau_j = np.interp(grid * (t[-1] / (m dt)), t, tau)`` and the leader's (x, y), z and yaw
    there (``np.interp`` over ``tau``), with ``idx = clip(searchsorted(tau, tau_j, 'right') - 1,
    0, len - 1)``. Returns (t, grid, tau_j, xy (M, 2), z, yaw, idx): one pass instead of ~12
    numpy calls and copies (searches as pointer walks: both queries are sorted)."""
    n = tau.shape[0]
    t = np.empty(n)
    t[0] = 0.0
    for k in range(1, n):
        t[k] = t[k - 1] + 0.5 * (sigma[k] + sigma[k - 1]) * (tau[k] - tau[k - 1])
    total = t[n - 1]
    m = max(math.ceil(total / dt - 1e-9), 1)
    scale = total / (m * dt)
    grid = np.empty(m + 1)
    tau_j = np.empty(m + 1)
    xy_out = np.empty((m + 1, 2))
    z_out, yaw_out = np.empty(m + 1), np.empty(m + 1)
    idx = np.empty(m + 1, dtype=np.int64)
    j = 0
    q = 0
    for i in range(m + 1):
        grid[i] = i * dt
        xv = grid[i] * scale
        j = _walk(t, xv, j)
        tv = _interp_at(xv, t, tau, j)
        tau_j[i] = tv
        q = _walk(tau, tv, q)
        idx[i] = q if tv >= tau[0] else 0
        if tv < tau[0]:
            xy_out[i, 0], xy_out[i, 1], z_out[i], yaw_out[i] = xy[0, 0], xy[0, 1], z[0], yaw[0]
        elif tv >= tau[n - 1]:
            xy_out[i, 0], xy_out[i, 1], z_out[i], yaw_out[i] = xy[n - 1, 0], xy[n - 1, 1], z[n - 1], yaw[n - 1]
        elif tv == tau[q]:
            xy_out[i, 0], xy_out[i, 1], z_out[i], yaw_out[i] = xy[q, 0], xy[q, 1], z[q], yaw[q]
        else:
            x0, x1 = tau[q], tau[q + 1]
            xy_out[i, 0] = _lerp(tv, x0, x1, xy[q, 0], xy[q + 1, 0])
            xy_out[i, 1] = _lerp(tv, x0, x1, xy[q, 1], xy[q + 1, 1])
            z_out[i] = _lerp(tv, x0, x1, z[q], z[q + 1])
            yaw_out[i] = _lerp(tv, x0, x1, yaw[q], yaw[q + 1])
    return t, grid, tau_j, xy_out, z_out, yaw_out, idx


@jit
def arclength_kernel(xy: FloatArray, out: FloatArray) -> None:
    """:func:`agri_formation.lateral.arclength_m` into ``out``: ``cumsum`` of ``sqrt(dx*dx + dy*dy)``."""
    out[0] = 0.0
    for k in range(1, xy.shape[0]):
        dx = xy[k, 0] - xy[k - 1, 0]
        dy = xy[k, 1] - xy[k - 1, 1]
        out[k] = out[k - 1] + math.sqrt(dx * dx + dy * dy)


@jit
def positions_kernel(xy: FloatArray, s: FloatArray, axis: FloatArray, z: FloatArray, out: FloatArray) -> None:
    """``out[i, k] = (xy[k] + s[i, k] axis[k], z[k])`` (n, N, 3): the drones on the cross lines
    (numpy's ``xy + s * axis``, the product first)."""
    for i in range(s.shape[0]):
        for k in range(s.shape[1]):
            out[i, k, 0] = xy[k, 0] + s[i, k] * axis[k, 0]
            out[i, k, 1] = xy[k, 1] + s[i, k] * axis[k, 1]
            out[i, k, 2] = z[k]


@jit
def refine_excess_kernel(
    sigma: FloatArray, tau_s: FloatArray, tau_j: FloatArray, speed: FloatArray, acc: FloatArray,
    moving: BoolArray, max_accel: float, max_speed: float, excess: FloatArray,
) -> bool:
    """The excess of :func:`agri_formation.timelaw.refine_warp` over the leader's samples
    ``tau_s`` into ``excess``; False (``excess`` untouched) when no retimed sample exceeds a
    limit by more than 0.1 %. numpy's form step for step: ``ratio = max(acc / a, v / v_max)``
    where moving (else 0), ``idx = clip(searchsorted(tau_j, tau_s), 0, M - 1)``, the scatter-max
    ``peak`` of the ratios at ``clip(searchsorted(tau_s, tau_j), 0, L - 1)``,
    ``near = max(ratio[idx], ratio[max(idx - 1, 0)], peak, peak shifted by one)`` and
    ``sigma * near * 1.03 - sigma`` where ``near > 1.001`` (searches as pointer walks: both
    arrays are sorted)."""
    n_new, n_lead = tau_j.shape[0], tau_s.shape[0]
    ratio = np.empty(n_new)
    over = False
    for q in range(n_new):
        ratio[q] = max(acc[q] / max_accel, speed[q] / max_speed) if moving[q] else 0.0
        if not ratio[q] <= 1.0 + 1e-3:
            over = True
    if not over:
        return False
    peak = np.zeros(n_lead)
    k = 0
    for q in range(n_new):  # searchsorted(tau_s, tau_j[q]), side left
        while k < n_lead and tau_s[k] < tau_j[q]:
            k += 1
        t = min(k, n_lead - 1)
        peak[t] = max(peak[t], ratio[q])
    q = 0
    for k in range(n_lead):  # searchsorted(tau_j, tau_s[k]), side left
        while q < n_new and tau_j[q] < tau_s[k]:
            q += 1
        i = min(q, n_new - 1)
        nxt = peak[k + 1] if k + 1 < n_lead else 0.0
        near = max(max(max(ratio[i], ratio[max(i - 1, 0)]), peak[k]), nxt)  # noqa: PLW3301 (numpy's order)
        excess[k] = sigma[k] * near * 1.03 - sigma[k] if near > 1.0 + 1e-3 else 0.0
    return True


@jit
def leg_kernel(start: FloatArray, end: FloatArray, lam: FloatArray, out: FloatArray) -> None:
    """``out[i, k] = start[i] + lam[k] (end[i] - start[i])`` (n, M, 3), numpy's broadcast
    of :func:`agri_formation.mission.leg` (the difference, then the product, then the sum)."""
    for i in range(start.shape[0]):
        for k in range(lam.shape[0]):
            for c in range(3):
                out[i, k, c] = start[i, c] + lam[k] * (end[i, c] - start[i, c])


@jit
def progress_kernel(
    m: int, dt: float, scale: float, t_acc: float, t_total: float, half_accel: float, d_acc: float, v_top: float,
    distance: float,
) -> FloatArray:
    """:func:`agri_formation.mission.progress_profile`'s samples in numpy's order of operations:
    ``t = (k dt) scale`` (k = 1 .. m), ``s`` = ``half_accel t^2`` before ``t_acc``, ``d_acc +
    v_top (t - t_acc)`` up to ``t_total - t_acc``, ``distance - half_accel max(t_total - t, 0)^2``
    after, and ``clip(s / distance, 0, 1)`` ending on 1 (``half_accel`` = ``0.5 accel``)."""
    out = np.empty(m)
    cruise_end = t_total - t_acc
    for k in range(m):
        t = (float(k + 1) * dt) * scale
        if t < t_acc:
            v = half_accel * (t * t)
        elif t <= cruise_end:
            v = d_acc + v_top * (t - t_acc)
        else:
            r = max(t_total - t, 0.0)
            v = distance - half_accel * (r * r)
        out[k] = min(max(v / distance, 0.0), 1.0)
    out[m - 1] = 1.0
    return out

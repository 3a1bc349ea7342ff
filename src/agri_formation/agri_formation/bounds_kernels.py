"""numba kernels of the detours' bounds (:func:`agri_formation.deform.lateral_bounds`):
per keep-out run, the widest cross line, the side of each blocked drone and the bounds
it sets, and the stretches where a bound asks a drone to move.

They compute what the numpy form computed (comparisons and ``min``/``max`` only, no
arithmetic beyond the chords of :func:`chord_runs_kernel`),
so the bounds are identical; IEEE arithmetic (:func:`agri_common.jit.jit`).
"""

# ruff: noqa: PLR0917  (numba kernels take positional arguments only)
from __future__ import annotations

import math

import numpy as np

from agri_common.jit import jit
from agri_common.types import BoolArray, FloatArray, IntArray
from agri_formation.kernels import best_split_kernel


@jit
def chord_runs_kernel(
    origin: FloatArray, axis: FloatArray, centers: FloatArray, radii: FloatArray, offsets: FloatArray, tol: float,
    a: FloatArray, b: FloatArray, h: FloatArray, w: FloatArray,
) -> IntArray:
    """The runs of cross lines on which keep-out ``k`` has some lane strictly inside its chord
    (``tol``), as rows (k, start, stop), half-open, and the chords ``[a, b]`` = ``c -+ h`` with
    the half-chord ``h`` (NaN: the line misses the disc) and the centre's signed distance ``w``
    (:func:`agri_formation.lateral.keepout_chords`, IEEE arithmetic in numpy's order) into the
    (N, K) arrays, on the lines of the runs only (every other row is left as it is: no
    consumer reads it). One pass over the lines instead of four over (N, K) arrays (chords,
    ``c - h``, ``c + h``, the runs), with the same arithmetic, so the runs and bounds are the same."""
    n_lines, n_k = origin.shape[0], centers.shape[0]
    lo_off, hi_off = np.min(offsets), np.max(offsets)
    hit = np.zeros((n_k, n_lines + 1), dtype=np.bool_)
    for j in range(n_lines):
        ax, ay = axis[j, 0], axis[j, 1]
        for k in range(n_k):
            rx = centers[k, 0] - origin[j, 0]
            ry = centers[k, 1] - origin[j, 1]
            wk = rx * ay - ry * ax
            h2 = radii[k] * radii[k] - wk * wk
            if not h2 > 0.0:
                continue
            c = rx * ax + ry * ay
            hk = math.sqrt(h2)
            lo, hi = (c - hk) + tol, (c + hk) - tol
            if hi > lo_off and lo < hi_off:  # the chord meets the lanes' span
                for i in range(offsets.shape[0]):
                    if offsets[i] > lo and offsets[i] < hi:
                        hit[k, j] = True
                        break
    count = 0
    line = np.zeros(n_lines, dtype=np.bool_)
    for k in range(n_k):
        for j in range(n_lines):
            if hit[k, j]:
                line[j] = True
                if j == 0 or not hit[k, j - 1]:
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
    for j in range(n_lines):
        if not line[j]:
            continue
        ax, ay = axis[j, 0], axis[j, 1]
        for k in range(n_k):
            rx = centers[k, 0] - origin[j, 0]
            ry = centers[k, 1] - origin[j, 1]
            c = rx * ax + ry * ay
            wk = rx * ay - ry * ax
            w[j, k] = wk
            h2 = radii[k] * radii[k] - wk * wk
            hk = math.sqrt(h2) if h2 > 0.0 else np.nan
            h[j, k] = hk
            a[j, k] = c - hk
            b[j, k] = c + hk
    return out


@jit
def widest_kernel(runs: IntArray, w: FloatArray) -> IntArray:
    """Per run (k, start, stop), the first cross line of the run nearest keep-out k's
    centre (``start + argmin |w[start:stop, k]|``)."""
    out = np.empty(runs.shape[0], dtype=np.int64)
    for t in range(runs.shape[0]):
        k, r0, r1 = runs[t, 0], runs[t, 1], runs[t, 2]
        best, at = np.inf, r0
        for j in range(r0, r1):
            v = abs(w[j, k])
            if v < best:
                best, at = v, j
        out[t] = at
    return out


@jit
def bounds_kernel(
    runs: IntArray, a: FloatArray, b: FloatArray, h: FloatArray, offsets: FloatArray, ks: IntArray,
    lo_f: FloatArray, hi_f: FloatArray, tol: float, d: float, clear_weight: float, widen: float,
    lower: FloatArray, upper: FloatArray,
) -> None:
    """The bounds of every run (rows k, start, stop) into ``lower`` / ``upper`` (n, N): the
    drones strictly inside keep-out k's chord (``tol``) are blocked; at the run's widest
    line ``ks`` the split of :func:`agri_formation.kernels.best_split_kernel` (field limits
    ``lo_f``/``hi_f`` there) sends the lower ones below the chord, the others above; each
    bound ``widen`` beyond the chord, but not beyond the field limits at ``ks`` (0: the chord)."""
    n, n_k = offsets.shape[0], h.shape[1]
    blocked = np.zeros(n, dtype=np.bool_)
    for t in range(runs.shape[0]):
        k, r0, r1 = runs[t, 0], runs[t, 1], runs[t, 2]
        m = 0
        for i in range(n):
            blocked[i] = False
            for j in range(r0, r1):
                if h[j, k] == h[j, k] and offsets[i] > a[j, k] + tol and offsets[i] < b[j, k] - tol:
                    blocked[i] = True
                    break
            if blocked[i]:
                m += 1
        idx = np.empty(m, dtype=np.int64)
        m = 0
        for i in range(n):
            if blocked[i]:
                idx[m] = i
                m += 1
        s = ks[t]
        n_c = 0
        for j in range(n_k):
            if h[s, j] == h[s, j]:
                n_c += 1
        chords = np.empty((n_c, 2))
        n_c = 0
        for j in range(n_k):
            if h[s, j] == h[s, j]:
                chords[n_c, 0], chords[n_c, 1] = a[s, j], b[s, j]
                n_c += 1
        split = best_split_kernel(offsets, idx, a[s, k], b[s, k], lo_f[t], hi_f[t], chords, blocked, d,
                                  clear_weight)
        for rank in range(m):
            i = idx[rank]
            for j in range(r0, r1):
                if h[j, k] == h[j, k] and offsets[i] > a[j, k] + tol and offsets[i] < b[j, k] - tol:
                    if rank < split:
                        ub = a[j, k]
                        if widen > 0.0:  # not beyond the field limit where the chord is within it
                            ub = min(ub, max(ub - widen, lo_f[t]))
                        upper[i, j] = min(upper[i, j], ub)
                    else:
                        lb = b[j, k]
                        if widen > 0.0:
                            lb = max(lb, min(lb + widen, hi_f[t]))
                        lower[i, j] = max(lower[i, j], lb)


@jit
def active_kernel(runs: IntArray, lower: FloatArray, upper: FloatArray, offsets: FloatArray,
                  active: BoolArray) -> float:
    """``active[j]`` where, on a run's lines, some bound asks its drone to move (a lower
    bound above the lane or an upper bound below it); returns the largest such move."""
    r_max = 0.0
    for t in range(runs.shape[0]):
        for j in range(runs[t, 1], runs[t, 2]):
            for i in range(offsets.shape[0]):
                lo, up = lower[i, j], upper[i, j]
                e = max(lo - offsets[i] if np.isfinite(lo) else 0.0, offsets[i] - up if np.isfinite(up) else 0.0)
                r_max = max(r_max, e)
                if e > 0.0:
                    active[j] = True
    return r_max

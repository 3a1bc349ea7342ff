"""numba kernels of the time law (:mod:`agri_planner.timelaw`): one compiled pass each.

Each kernel is the arithmetic of the numpy formulation in :mod:`agri_planner.timelaw_numpy`
(the reference; ``test_timelaw_kernels.py`` holds them together to 1e-9 on the paper
fields and on random polylines), written as loops so that the whole time law costs a
few tenths of a millisecond instead of some 150 numpy passes over 5-15 thousand points:

- :func:`resample_kernel`, :func:`smooth_kernel`, :func:`geometry_kernel`: arc-length
  resampling, Gaussian smoothing, arc length, tangents and curvature. The smoothing
  skips the points whose whole window lies on one straight run of the input polyline
  (a symmetric kernel maps equally spaced collinear points onto themselves, so those
  points are unchanged up to rounding);
- :func:`speed_profile_kernel`, :func:`node_times`: the capped forward / backward
  acceleration passes and the node times;
- :func:`sample_kernel`: the samples at ``dt``, walking the node times with one pointer.

Signatures are given, so the kernels are compiled (or loaded from numba's on-disk cache
in ``__pycache__``, ``cache=True``) when this module is imported, never in a plan: the
planner_node pays that once at start-up, and ``./agri bench planner`` reports the first
plan of each method separately (``first_plan_ms``). No fast-math: the results are the
IEEE arithmetic of the reference, only the order of the smoothing sums differs.
"""

from __future__ import annotations

import math

import numpy as np

from agri_common.jit import jit_signature as jit
from agri_common.types import BoolArray, FloatArray, IntArray, UInt8Array

COLLINEAR_SINE = 1e-10
"""Consecutive input segments whose unit directions' cross product is below this (and
whose dot product is positive) belong to one straight run. Rounding of points ~150 m
from the origin spaced 0.1 m apart gives ~1e-13; any real bend is far above 1e-10."""


@jit("Tuple((float64[:, :], uint8[:], int64[:, :], float64))(float64[:, :], uint8[:], float64)")
def resample_kernel(
    path: FloatArray, path_ph: UInt8Array, resample_m: float
) -> tuple[FloatArray, UInt8Array, IntArray, float]:  # pragma: no cover - numba
    """``path`` (M >= 2, 2) with its segment phases (M - 1,) resampled every ``resample_m``
    or less of arc length (n = ceil(length / resample_m) + 1 equal steps, both ends kept),
    after dropping the zero-length (<= 1e-12 m) segments with their end points.

    Returns ``(xy, phases, runs, length)``: the points (n, 2), the phase of each point's
    input segment, (2, n) the first and last resampled index of each point's straight run
    (consecutive input segments within :data:`COLLINEAR_SINE` of one direction), and the
    polyline's length (m); ``xy`` is empty when no segment has a length.
    """
    m_in = path.shape[0]
    p = np.empty((m_in, 2))
    ph = np.empty(m_in, dtype=np.uint8)
    s_in = np.empty(m_in)
    p[0, 0], p[0, 1] = path[0, 0], path[0, 1]
    s_in[0] = 0.0
    m = 1
    acc = 0.0
    contiguous = True  # path[k] is the last kept point (no segment dropped since)
    for k in range(m_in - 1):
        # libm hypot, as np.hypot: the node arc lengths are the numpy law's to the bit,
        # so a resampled point on a node takes the same segment (and phase).
        d = math.hypot(path[k + 1, 0] - path[k, 0], path[k + 1, 1] - path[k, 1])
        if d > 1e-12:
            p[m, 0], p[m, 1] = path[k + 1, 0], path[k + 1, 1]
            ph[m - 1] = path_ph[k]
            if not contiguous:  # the kept segment starts at an earlier point
                d = math.hypot(p[m, 0] - p[m - 1, 0], p[m, 1] - p[m - 1, 1])
            acc += d
            s_in[m] = acc
            m += 1
            contiguous = True
        else:
            contiguous = False
    if m < 2:
        return np.empty((0, 2)), np.empty(0, dtype=np.uint8), np.empty((2, 0), dtype=np.int64), 0.0
    total = s_in[m - 1]
    n = max(2, math.ceil(total / resample_m) + 1)
    run = np.empty(m - 1, dtype=np.int64)
    run[0] = 0
    for k in range(1, m - 1):
        ax, ay = p[k, 0] - p[k - 1, 0], p[k, 1] - p[k - 1, 1]
        bx, by = p[k + 1, 0] - p[k, 0], p[k + 1, 1] - p[k, 1]
        lens = (s_in[k] - s_in[k - 1]) * (s_in[k + 1] - s_in[k])
        straight = abs(ax * by - ay * bx) < COLLINEAR_SINE * lens and ax * bx + ay * by > 0.0
        run[k] = run[k - 1] if straight else run[k - 1] + 1
    xy = np.empty((n, 2))
    phases = np.empty(n, dtype=np.uint8)
    runs = np.empty(n, dtype=np.int64)
    step = total / (n - 1)  # np.linspace(0, total, n)
    j = 0
    h = s_in[1] - s_in[0]
    gx, gy = (p[1, 0] - p[0, 0]) / h, (p[1, 1] - p[0, 1]) / h
    for i in range(n):
        s = i * step if i < n - 1 else total
        if j < m - 2 and s_in[j + 1] <= s:
            while j < m - 2 and s_in[j + 1] <= s:
                j += 1
            h = s_in[j + 1] - s_in[j]
            gx, gy = (p[j + 1, 0] - p[j, 0]) / h, (p[j + 1, 1] - p[j, 1]) / h
        xy[i, 0] = gx * (s - s_in[j]) + p[j, 0]
        xy[i, 1] = gy * (s - s_in[j]) + p[j, 1]
        phases[i] = ph[j]
        runs[i] = run[j]
    xy[n - 1, 0] = p[m - 1, 0]
    xy[n - 1, 1] = p[m - 1, 1]
    bounds = np.empty((2, n), dtype=np.int64)
    first = 0
    for i in range(n):
        if runs[i] != runs[first]:
            first = i
        bounds[0, i] = first
    last = n - 1
    for i in range(n - 1, -1, -1):
        if runs[i] != runs[last]:
            last = i
        bounds[1, i] = last
    return xy, phases, bounds, total


@jit("void(float64[:, :], int64[:, :], float64, float64[:, :])")
def smooth_kernel(xy: FloatArray, bounds: IntArray, sigma_samples: float, out: FloatArray) -> None:  # pragma: no cover
    """Gaussian smoothing of ``xy`` (n, 2) into ``out``, ends padded by point reflection.

    A point whose window ``i - half .. i + half`` (clamped to the ends, whose padding
    reflects the same run) lies within one straight run is copied unchanged.
    """
    n = xy.shape[0]
    if sigma_samples <= 0.0 or n < 3:
        out[:, :] = xy
        return
    half = max(1, math.ceil(3.0 * sigma_samples))
    half = min(half, n - 1)
    nw = 2 * half + 1
    w = np.empty(nw)
    wsum = 0.0
    for k in range(-half, half + 1):
        w[k + half] = math.exp(-0.5 * (k / sigma_samples) ** 2)
    for k in range(2 * half + 1):
        wsum += w[k]
    for k in range(2 * half + 1):
        w[k] /= wsum
    for i in range(n):
        lo, hi = max(i - half, 0), min(i + half, n - 1)
        if bounds[0, i] <= lo and bounds[1, i] >= hi:
            out[i, 0] = xy[i, 0]
            out[i, 1] = xy[i, 1]
            continue
        if i - half >= 0 and i + half <= n - 1:
            # Interior window: four partial sums (independent chains, ~4x the throughput).
            x0 = x1 = x2 = x3 = 0.0
            y0 = y1 = y2 = y3 = 0.0
            base = i - half
            k = 0
            while k + 3 < nw:
                x0 += w[k] * xy[base + k, 0]
                y0 += w[k] * xy[base + k, 1]
                x1 += w[k + 1] * xy[base + k + 1, 0]
                y1 += w[k + 1] * xy[base + k + 1, 1]
                x2 += w[k + 2] * xy[base + k + 2, 0]
                y2 += w[k + 2] * xy[base + k + 2, 1]
                x3 += w[k + 3] * xy[base + k + 3, 0]
                y3 += w[k + 3] * xy[base + k + 3, 1]
                k += 4
            while k < nw:
                x0 += w[k] * xy[base + k, 0]
                y0 += w[k] * xy[base + k, 1]
                k += 1
            out[i, 0] = (x0 + x1) + (x2 + x3)
            out[i, 1] = (y0 + y1) + (y2 + y3)
            continue
        sx = 0.0
        sy = 0.0
        for k in range(-half, half + 1):
            q = i + k
            if q < 0:  # point reflection about the first point
                px, py = 2.0 * xy[0, 0] - xy[-q, 0], 2.0 * xy[0, 1] - xy[-q, 1]
            elif q > n - 1:  # ... and about the last
                r = 2 * (n - 1) - q
                px, py = 2.0 * xy[n - 1, 0] - xy[r, 0], 2.0 * xy[n - 1, 1] - xy[r, 1]
            else:
                px, py = xy[q, 0], xy[q, 1]
            sx += w[k + half] * px
            sy += w[k + half] * py
        out[i, 0] = sx
        out[i, 1] = sy


@jit("void(float64[:, :], float64[:], float64[:, :], float64[:])")
def geometry_kernel(xy: FloatArray, s: FloatArray, tangent: FloatArray, kappa: FloatArray) -> None:  # pragma: no cover
    """Arc length (made strictly increasing), unit tangents and curvature of ``xy`` (n, 2).

    The derivatives are ``np.gradient`` on the arc length (edge order 1, numpy's
    central-difference weights), as in the reference; the weights of each point are
    computed once for the four differentiated coordinates.
    """
    n = xy.shape[0]
    acc = 0.0
    s[0] = 0.0
    for i in range(1, n):
        dx, dy = xy[i, 0] - xy[i - 1, 0], xy[i, 1] - xy[i - 1, 1]
        acc += math.sqrt(dx * dx + dy * dy)
        s[i] = acc
    run_max = -np.inf
    for i in range(n):
        run_max = max(run_max, s[i] + i * 1e-12)
        s[i] = run_max
    h0 = s[1] - s[0]
    uniform = True
    for i in range(1, n - 1):
        if s[i + 1] - s[i] != h0:
            uniform = False
            break
    wa, wb, wc = np.empty(n), np.empty(n), np.empty(n)
    for i in range(1, n - 1):
        if uniform:
            wa[i], wb[i], wc[i] = 0.0, 0.0, 0.0
        else:
            dx1, dx2 = s[i] - s[i - 1], s[i + 1] - s[i]
            wa[i] = -(dx2) / (dx1 * (dx1 + dx2))
            wb[i] = (dx2 - dx1) / (dx1 * dx2)
            wc[i] = dx1 / (dx2 * (dx1 + dx2))
    for i in range(n):
        if i == 0:
            gx, gy = (xy[1, 0] - xy[0, 0]) / h0, (xy[1, 1] - xy[0, 1]) / h0
        elif i == n - 1:
            h = s[n - 1] - s[n - 2]
            gx, gy = (xy[n - 1, 0] - xy[n - 2, 0]) / h, (xy[n - 1, 1] - xy[n - 2, 1]) / h
        elif uniform:
            gx, gy = (xy[i + 1, 0] - xy[i - 1, 0]) / (2.0 * h0), (xy[i + 1, 1] - xy[i - 1, 1]) / (2.0 * h0)
        else:
            gx = wa[i] * xy[i - 1, 0] + wb[i] * xy[i, 0] + wc[i] * xy[i + 1, 0]
            gy = wa[i] * xy[i - 1, 1] + wb[i] * xy[i, 1] + wc[i] * xy[i + 1, 1]
        norm = math.sqrt(gx * gx + gy * gy)
        if norm == 0.0:
            norm = 1.0
        tangent[i, 0] = gx / norm
        tangent[i, 1] = gy / norm
    for i in range(n):
        if i == 0:
            gx, gy = (tangent[1, 0] - tangent[0, 0]) / h0, (tangent[1, 1] - tangent[0, 1]) / h0
        elif i == n - 1:
            h = s[n - 1] - s[n - 2]
            gx, gy = (tangent[n - 1, 0] - tangent[n - 2, 0]) / h, (tangent[n - 1, 1] - tangent[n - 2, 1]) / h
        elif uniform:
            gx = (tangent[i + 1, 0] - tangent[i - 1, 0]) / (2.0 * h0)
            gy = (tangent[i + 1, 1] - tangent[i - 1, 1]) / (2.0 * h0)
        else:
            gx = wa[i] * tangent[i - 1, 0] + wb[i] * tangent[i, 0] + wc[i] * tangent[i + 1, 0]
            gy = wa[i] * tangent[i - 1, 1] + wb[i] * tangent[i, 1] + wc[i] * tangent[i + 1, 1]
        kappa[i] = tangent[i, 0] * gy - tangent[i, 1] * gx


@jit("float64[:](float64[:], float64[:], float64[:], float64, float64)")
def speed_profile_kernel(
    s: FloatArray, kappa: FloatArray, v_max2: FloatArray, a_n: float, two_a: float
) -> FloatArray:  # pragma: no cover - numba
    """Speed along the arc ``s`` capped by ``v_max2`` (per point, m^2/s^2) and ``v^2 |kappa| <= a_n``
    (each point also by its neighbours' curvature), 0 at both ends, with forward and
    backward passes bounding ``d(v^2)/ds`` by ``two_a``."""
    n = s.shape[0]
    cap2 = np.empty(n)
    for i in range(n):
        k = abs(kappa[i])
        if i > 0:
            k = max(k, abs(kappa[i - 1]))
        if i < n - 1:
            k = max(k, abs(kappa[i + 1]))
        cap2[i] = min(v_max2[i], a_n / k)
    cap2[0] = 0.0
    cap2[n - 1] = 0.0
    fwd = np.empty(n)
    run = np.inf
    for i in range(n):
        run = min(run, cap2[i] - two_a * s[i])
        fwd[i] = two_a * s[i] + run
    out = np.empty(n)
    run = np.inf
    for i in range(n - 1, -1, -1):
        s_rev = s[n - 1] - s[i]
        run = min(run, cap2[i] - two_a * s_rev)
        out[i] = math.sqrt(max(min(fwd[i], two_a * s_rev + run), 0.0))
    return out


@jit("float64[:](float64[:], float64[:])")
def node_times(s: FloatArray, v: FloatArray) -> FloatArray:  # pragma: no cover - numba
    """Time at each node of the arc ``s`` at speeds ``v`` (constant tangential
    acceleration between nodes: ``dt = 2 ds / (v_i + v_i+1)``)."""
    n = s.shape[0]
    t = np.empty(n)
    t[0] = 0.0
    acc = 0.0
    for i in range(n - 1):
        acc += 2.0 * (s[i + 1] - s[i]) / max(v[i] + v[i + 1], 1e-12)
        t[i + 1] = acc
    return t


@jit(
    "void(float64[:], float64[:], float64[:], float64[:], float64[:, :], float64[:, :], float64[:], uint8[:], "
    "float64, uint8, float64[:, :], float64[:, :], float64[:, :], float64[:], float64[:], float64[:], uint8[:], "
    "boolean[:])"
)
def sample_kernel(  # noqa: PLR0917 - numba kernels take positional arrays
    t: FloatArray, t_nodes: FloatArray, s: FloatArray, v: FloatArray, xy: FloatArray, tangent: FloatArray,
    kappa: FloatArray, phase: UInt8Array, altitude_m: float, spray_phase: int,
    pos: FloatArray, vel: FloatArray, acc: FloatArray, head_x: FloatArray, head_y: FloatArray, yaw_rate: FloatArray,
    ph_out: UInt8Array, spray: BoolArray,
) -> None:  # pragma: no cover - numba
    """The samples at times ``t``: position, velocity, acceleration, the unit heading
    ``head_x, head_y`` (its angle, ``np.arctan2`` then :func:`unwrap_kernel`, is the yaw:
    numpy's vectorised arctan2 is ten times faster than a scalar one here), yaw rate,
    phase and spray (phase == ``spray_phase``).
    Within node segment ``i`` the tangential acceleration is constant, so ``s(t)`` is
    exact piecewise-quadratic; the geometry is interpolated on segment ``i``."""
    n_seg = s.shape[0] - 1
    i = -1
    ds = a_t = gx = gy = gtx = gty = gk = 0.0
    for k in range(t.shape[0]):
        tk = t[k]
        j = max(i, 0)
        while j < n_seg - 1 and t_nodes[j + 1] <= tk:
            j += 1
        if j != i:  # a new segment: its slopes, once (a few samples share each)
            i = j
            ds = s[i + 1] - s[i]
            a_t = (v[i + 1] ** 2 - v[i] ** 2) / (2.0 * max(ds, 1e-12))
            inv_ds = 1.0 / ds  # one division for the five slopes (an ulp from dividing each)
            gx, gy = (xy[i + 1, 0] - xy[i, 0]) * inv_ds, (xy[i + 1, 1] - xy[i, 1]) * inv_ds
            gtx, gty = (tangent[i + 1, 0] - tangent[i, 0]) * inv_ds, (tangent[i + 1, 1] - tangent[i, 1]) * inv_ds
            gk = (kappa[i + 1] - kappa[i]) * inv_ds
        tau = tk - t_nodes[i]
        speed = max(v[i] + a_t * tau, 0.0)
        s_t = min(s[i] + v[i] * tau + 0.5 * a_t * tau * tau, s[i + 1])
        off = s_t - s[i]
        x = gx * off + xy[i, 0]
        y = gy * off + xy[i, 1]
        tx = gtx * off + tangent[i, 0]
        ty = gty * off + tangent[i, 1]
        inv_tn = 1.0 / math.sqrt(tx * tx + ty * ty)
        tx *= inv_tn
        ty *= inv_tn
        kap = gk * off + kappa[i]
        a_n = speed * speed * kap
        pos[k, 0] = x
        pos[k, 1] = y
        pos[k, 2] = altitude_m
        vel[k, 0] = speed * tx
        vel[k, 1] = speed * ty
        vel[k, 2] = 0.0
        acc[k, 0] = a_t * tx - a_n * ty
        acc[k, 1] = a_t * ty + a_n * tx
        acc[k, 2] = 0.0
        head_x[k] = tx
        head_y[k] = ty
        yaw_rate[k] = speed * kap
        ph_out[k] = phase[i + 1] if s_t >= s[i + 1] else phase[i]
        spray[k] = ph_out[k] == spray_phase


@jit("void(float64[:])")
def unwrap_kernel(p: FloatArray) -> None:  # pragma: no cover - numba
    """``np.unwrap(p)`` (period 2 pi) in place: only the jumps of pi or more are corrected."""
    correction = 0.0
    prev = p[0]
    for k in range(1, p.shape[0]):
        raw = p[k]
        d = raw - prev
        if abs(d) >= math.pi:
            dmod = (d + math.pi) % (2.0 * math.pi) - math.pi
            if dmod == -math.pi and d > 0:
                dmod = math.pi
            correction += dmod - d
        prev = raw
        p[k] = raw + correction


@jit("void(float64[:], float64, float64)")
def sample_times(t: FloatArray, dt_s: float, duration_s: float) -> None:  # pragma: no cover - numba
    """``t`` = ``np.arange(0, duration_s, dt_s)`` (``k * dt_s``), and ``duration_s`` in a
    last extra element if ``t`` has one."""
    m = math.ceil(duration_s / dt_s)
    for k in range(t.shape[0]):
        t[k] = k * dt_s if k < m else duration_s

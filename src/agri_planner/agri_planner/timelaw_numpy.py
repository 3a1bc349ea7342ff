"""The time law in plain numpy: the reference of the compiled one.

:mod:`agri_planner.timelaw` runs the numba kernels of :mod:`agri_planner.timelaw_kernels`;
this module is the same law as vectorised numpy (the formulation the kernels were
written from), kept as the reference the tests hold them to. See :mod:`agri_planner.timelaw` for the law itself.
"""

from __future__ import annotations

import math

import numpy as np

from agri_common.trajectory import LEADER_ID, Trajectory
from agri_common.types import FloatArray, IntArray, Phase, UInt8Array
from agri_planner.errors import PlannerError
from agri_planner.timelaw import SmoothPath, TimeLawConfig, checked_path, speed_caps2


def clean_path(path_xy_m: FloatArray, phase: UInt8Array) -> tuple[FloatArray, UInt8Array]:
    """``(points, phases)`` of a path (M, 2) with M - 1 segment phases, without its
    zero-length (<= 1e-12 m) segments; raises PlannerError for a bad shape or no length.
    (The compiled resampling drops those segments itself.)
    """
    p, ph = checked_path(path_xy_m, phase)
    d = np.diff(p, axis=0)
    long_enough = np.hypot(d[:, 0], d[:, 1]) > 1e-12
    if not long_enough.all():
        p, ph = p[np.concatenate([[True], long_enough])], ph[long_enough]
        if len(p) < 2:
            raise PlannerError("path has zero length")
    return np.ascontiguousarray(p), np.ascontiguousarray(ph)


def _gaussian_smooth(xy: FloatArray, sigma_samples: float) -> FloatArray:
    if sigma_samples <= 0 or len(xy) < 3:
        return xy
    half = max(1, math.ceil(3.0 * sigma_samples))
    half = min(half, len(xy) - 1)
    k = np.arange(-half, half + 1, dtype=np.float64)
    w = np.exp(-0.5 * (k / sigma_samples) ** 2)
    w /= w.sum()
    head = 2.0 * xy[0] - xy[half:0:-1]
    tail = 2.0 * xy[-1] - xy[-2 : -half - 2 : -1]
    padded = np.concatenate([head, xy, tail])
    out = np.column_stack([np.convolve(padded[:, j], w, mode="valid") for j in range(2)])
    return np.asarray(out, dtype=np.float64)


def segment_index(nodes: FloatArray, samples: FloatArray) -> IntArray:
    """``np.searchsorted(nodes, samples, side="right") - 1`` for sorted ``nodes`` and ``samples``.

    The exact same indices, found by searching the nodes in the samples (one binary
    search per node, not per sample) and repeating each node's index over its samples:
    the time law has 2-3 times more samples than path nodes.
    """
    first = np.searchsorted(samples, nodes, side="left")  # first sample at or after each node
    counts = np.diff(first, prepend=0, append=len(samples))
    return np.repeat(np.arange(-1, len(nodes), dtype=np.intp), counts)


_GradientWeights = tuple[FloatArray, FloatArray, FloatArray, FloatArray, bool]


def _gradient_weights(s: FloatArray) -> _GradientWeights:
    """The central-difference weights of ``np.gradient(f, s)``, computed once for several ``f``."""
    h = np.diff(s)
    if bool((h == h[0]).all()):  # np.gradient's uniform-spacing case
        return h, h, h, h, True
    dx1, dx2 = h[:-1], h[1:]
    a = -(dx2) / (dx1 * (dx1 + dx2))
    b = (dx2 - dx1) / (dx1 * dx2)
    c = dx1 / (dx2 * (dx1 + dx2))
    return h, a, b, c, False


def _gradient(f: FloatArray, w: _GradientWeights) -> FloatArray:
    """``np.gradient(f, s)`` (edge order 1, the same arithmetic) with weights from :func:`_gradient_weights`."""
    h, a, b, c, uniform = w
    out = np.empty_like(f)
    if uniform:
        out[1:-1] = (f[2:] - f[:-2]) / (2.0 * h[0])
    else:
        out[1:-1] = a * f[:-2] + b * f[1:-1] + c * f[2:]
    out[0] = (f[1] - f[0]) / h[0]
    out[-1] = (f[-1] - f[-2]) / h[-1]
    return out


def _unwrap(p: FloatArray) -> FloatArray:
    """``np.unwrap(p)`` (period 2 pi), correcting only at the jumps of pi or more."""
    dd = np.diff(p)
    jumps = np.flatnonzero(np.abs(dd) >= math.pi)
    if len(jumps) == 0:
        return p
    d = dd[jumps]
    ddmod = np.mod(d + math.pi, 2.0 * math.pi) - math.pi
    ddmod[(ddmod == -math.pi) & (d > 0)] = math.pi
    correction = np.zeros_like(dd)
    correction[jumps] = ddmod - d
    out = p.copy()
    out[1:] += np.cumsum(correction)
    return out


def smooth_path_numpy(path_xy_m: FloatArray, phase: UInt8Array, config: TimeLawConfig) -> SmoothPath:
    """Reference :func:`~agri_planner.timelaw.smooth_path`: resample ``path_xy_m`` (M, 2) by
    arc length, smooth it, and compute its geometry.

    ``phase`` (M - 1,) is the phase of each segment of the input polyline.
    """
    p, ph = clean_path(path_xy_m, phase)
    d = np.diff(p, axis=0)
    seg = np.hypot(d[:, 0], d[:, 1])
    s_in = np.concatenate([[0.0], np.cumsum(seg)])
    total = float(s_in[-1])
    if total <= 0:
        raise PlannerError("path has zero length")
    n = max(2, math.ceil(total / config.resample_m) + 1)
    s_u = np.linspace(0.0, total, n)
    # Linear interpolation at s_u (np.interp's formula), one segment search for x, y and phase.
    seg_idx = np.clip(segment_index(s_in, s_u), 0, len(ph) - 1)
    slope = d / np.diff(s_in)[:, None]
    xy = slope[seg_idx] * (s_u - s_in[seg_idx])[:, None] + p[seg_idx]
    xy[-1] = p[-1]
    phases = ph[seg_idx]
    xy = _gaussian_smooth(xy, config.smoothing_m / (total / (n - 1)))
    dxy = np.diff(xy, axis=0)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(dxy[:, 0], dxy[:, 1]))])
    s = np.maximum.accumulate(s + np.arange(n) * 1e-12)
    w = _gradient_weights(s)
    dx, dy = _gradient(xy[:, 0], w), _gradient(xy[:, 1], w)
    norm = np.hypot(dx, dy)
    norm[norm == 0] = 1.0
    tx, ty = dx / norm, dy / norm
    ddx, ddy = _gradient(tx, w), _gradient(ty, w)
    kappa = tx * ddy - ty * ddx
    return SmoothPath(xy, s, np.column_stack([tx, ty]), kappa, phases)


def speed_profile_numpy(sp: SmoothPath, config: TimeLawConfig) -> FloatArray:
    """Reference :func:`~agri_planner.timelaw.speed_profile`: speed (N,) along ``sp`` within
    the speed and acceleration bounds, 0 at both ends."""
    k = np.abs(sp.curvature_1pm)
    # The curvature between two points is interpolated, so cap each point by its neighbours' too.
    k_near = k.copy()
    np.maximum(k_near[:-1], k[1:], out=k_near[:-1])
    np.maximum(k_near[1:], k[:-1], out=k_near[1:])
    with np.errstate(divide="ignore", over="ignore"):
        cap2 = np.minimum(speed_caps2(sp, config), config.normal_accel_mps2 / k_near)  # the same per-point caps
    cap2[0] = cap2[-1] = 0.0
    two_a = 2.0 * config.tangential_accel_mps2
    s = sp.s_m
    fwd = two_a * s + np.minimum.accumulate(cap2 - two_a * s)
    s_rev = s[-1] - s
    bwd = two_a * s_rev + np.minimum.accumulate((cap2 - two_a * s_rev)[::-1])[::-1]
    return np.asarray(np.sqrt(np.maximum(np.minimum(fwd, bwd), 0.0)), dtype=np.float64)


def time_law_numpy(
    path_xy_m: FloatArray, phase: UInt8Array, config: TimeLawConfig, drone_id: int = LEADER_ID, plan_id: int = 0
) -> tuple[Trajectory, SmoothPath]:
    """Reference :func:`~agri_planner.timelaw.time_law`: the sampled trajectory and the smoothed path.

    Vectorised over the samples: each sample's path segment ``i`` comes from one search
    of the nodes' times in the sample times, and since ``s(t)`` stays within segment
    ``i`` the position, tangent and curvature are interpolated on that segment directly.
    """
    sp = smooth_path_numpy(path_xy_m, phase, config)
    v = speed_profile_numpy(sp, config)
    s_m = sp.s_m
    ds = np.diff(s_m)
    dt_seg = 2.0 * ds / np.maximum(v[:-1] + v[1:], 1e-12)
    t_nodes = np.concatenate([[0.0], np.cumsum(dt_seg)])
    acc_seg = (v[1:] ** 2 - v[:-1] ** 2) / (2.0 * np.maximum(ds, 1e-12))
    duration = float(t_nodes[-1])
    t = np.arange(0.0, duration, config.dt_s)
    if duration - t[-1] > 1e-9:
        t = np.append(t, duration)
    i = np.clip(segment_index(t_nodes, t), 0, len(ds) - 1)
    tau = t - t_nodes[i]
    a_t = acc_seg[i]
    v_i = v[i]
    speed = np.maximum(v_i + a_t * tau, 0.0)
    s_i, s_next = s_m[i], s_m[i + 1]
    s_t = np.minimum(s_i + v_i * tau + 0.5 * a_t * tau * tau, s_next)
    # s_i <= s_t <= s_next: interpolate on segment i (np.interp's formula, no search).
    off = s_t - s_i

    def lerp(f: FloatArray) -> FloatArray:
        return np.asarray((np.diff(f) / ds)[i] * off + f[i], dtype=np.float64)

    x, y = lerp(sp.xy_m[:, 0]), lerp(sp.xy_m[:, 1])
    tx, ty = lerp(sp.tangent[:, 0]), lerp(sp.tangent[:, 1])
    tn = np.sqrt(tx * tx + ty * ty)
    tx /= tn
    ty /= tn
    kappa = lerp(sp.curvature_1pm)
    a_n = speed * speed * kappa
    n = len(t)
    pos = np.empty((n, 3))
    pos[:, 0], pos[:, 1], pos[:, 2] = x, y, config.altitude_m
    vel = np.zeros((n, 3))
    vel[:, 0], vel[:, 1] = speed * tx, speed * ty
    acc = np.zeros((n, 3))
    acc[:, 0], acc[:, 1] = a_t * tx - a_n * ty, a_t * ty + a_n * tx
    # The phase of the node at or before s_t (s_t may sit exactly on node i + 1).
    ph = sp.phase[i + (s_t >= s_next)]
    traj = Trajectory(
        t_s=t,
        position_m=pos,
        velocity_mps=vel,
        acceleration_mps2=acc,
        yaw_rad=_unwrap(np.arctan2(ty, tx)),
        yaw_rate_radps=speed * kappa,
        spray=ph == Phase.SPRAY,
        phase=ph,
        drone_id=drone_id,
        plan_id=plan_id,
    )
    return traj, sp

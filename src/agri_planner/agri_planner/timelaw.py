"""Time law: a geometric leader path to a sampled :class:`Trajectory` (ENU, SI).

1. The polyline is resampled every ``resample_m`` of arc length and smoothed by a
   Gaussian of ``smoothing_m`` (standard deviation along the arc). The ends are padded
   by point reflection, so straight lines and both end points are preserved exactly.
2. Curvature ``kappa`` comes from the smoothed path. The speed is capped by the cruise
   speed and by the centripetal limit ``v^2 |kappa| <= a_n``; a forward and a backward
   pass bound the tangential acceleration by ``a_t``, both ends at rest. The total
   acceleration stays within ``accel_mps2`` because ``a_t = a_n = accel_mps2 / sqrt(2)``
   (``sqrt(a_t^2 + a_n^2) = accel_mps2``). Between resampled points the tangential
   acceleration is constant, so ``s(t)`` is exact piecewise-quadratic.
3. The trajectory is sampled every ``dt_s`` (100 Hz default, the control rate) with
   position, velocity ``v T``, acceleration ``a_t T + v^2 kappa N``, yaw = the path
   heading (unwrapped) and yaw rate ``v kappa``, at a constant altitude.

Each sample carries the phase of its path vertex (SPRAY on passes, TURN in turns);
the spray set-point is on exactly on SPRAY samples.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agri_common.trajectory import LEADER_ID, Trajectory
from agri_common.types import FloatArray, IntArray, Phase, UInt8Array
from agri_planner.errors import PlannerConfigError, PlannerError


@dataclass(frozen=True)
class TimeLawConfig:
    """Speed, acceleration and sampling of the leader trajectory.

    Attributes:
        speed_mps: cruise speed along the path (m/s); the paper gives none, 4 m/s is a
            typical spraying speed for a 20-40 kg multirotor.
        accel_mps2: bound on the total acceleration (m/s^2).
        dt_s: sample period (s).
        altitude_m: flight altitude above the field (m, ENU z).
        resample_m: arc-length spacing of the smoothed path (m).
        smoothing_m: standard deviation of the Gaussian path smoothing (m).
    """

    speed_mps: float = 4.0
    accel_mps2: float = 2.0
    dt_s: float = 0.01
    altitude_m: float = 5.0
    resample_m: float = 0.1
    smoothing_m: float = 1.0

    def __post_init__(self) -> None:
        for name in ("speed_mps", "accel_mps2", "dt_s", "altitude_m", "resample_m"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not (math.isfinite(v) and v > 0):
                raise PlannerConfigError(f"{name} must be finite and > 0, got {v!r}")
        if not (math.isfinite(self.smoothing_m) and self.smoothing_m >= 0):
            raise PlannerConfigError(f"smoothing_m must be finite and >= 0, got {self.smoothing_m!r}")

    @property
    def tangential_accel_mps2(self) -> float:
        """Tangential share of the acceleration bound (m/s^2)."""
        return self.accel_mps2 / math.sqrt(2.0)

    @property
    def normal_accel_mps2(self) -> float:
        """Centripetal share of the acceleration bound (m/s^2)."""
        return self.accel_mps2 / math.sqrt(2.0)


@dataclass(frozen=True)
class SmoothPath:
    """A resampled, smoothed path with its differential geometry.

    Attributes:
        xy_m: (N, 2) points (m).
        s_m: (N,) arc length (m).
        tangent: (N, 2) unit tangents.
        curvature_1pm: (N,) signed curvature (1/m, positive turning left).
        phase: (N,) phase of each point.
    """

    xy_m: FloatArray
    s_m: FloatArray
    tangent: FloatArray
    curvature_1pm: FloatArray
    phase: UInt8Array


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


def smooth_path(path_xy_m: FloatArray, phase: UInt8Array, config: TimeLawConfig) -> SmoothPath:
    """Resample ``path_xy_m`` (M, 2) by arc length, smooth it, and compute its geometry.

    ``phase`` (M - 1,) is the phase of each segment of the input polyline.
    """
    p = np.asarray(path_xy_m, dtype=np.float64)
    ph = np.asarray(phase, dtype=np.uint8)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2 or ph.shape != (len(p) - 1,):
        raise PlannerError(f"path must be (M >= 2, 2) with M - 1 phases, got {p.shape} and {ph.shape}")
    d = np.diff(p, axis=0)
    seg = np.hypot(d[:, 0], d[:, 1])
    long_enough = seg > 1e-12
    if not long_enough.all():
        p, ph = p[np.concatenate([[True], long_enough])], ph[long_enough]
        if len(p) < 2:
            raise PlannerError("path has zero length")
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


def speed_profile(sp: SmoothPath, config: TimeLawConfig) -> FloatArray:
    """Speed (N,) along ``sp`` within the speed and acceleration bounds, 0 at both ends."""
    k = np.abs(sp.curvature_1pm)
    # The curvature between two points is interpolated, so cap each point by its neighbours' too.
    k_near = k.copy()
    np.maximum(k_near[:-1], k[1:], out=k_near[:-1])
    np.maximum(k_near[1:], k[:-1], out=k_near[1:])
    with np.errstate(divide="ignore"):
        cap2 = np.minimum(config.speed_mps**2, config.normal_accel_mps2 / k_near)
    cap2[0] = cap2[-1] = 0.0
    two_a = 2.0 * config.tangential_accel_mps2
    s = sp.s_m
    fwd = two_a * s + np.minimum.accumulate(cap2 - two_a * s)
    s_rev = s[-1] - s
    bwd = two_a * s_rev + np.minimum.accumulate((cap2 - two_a * s_rev)[::-1])[::-1]
    return np.asarray(np.sqrt(np.maximum(np.minimum(fwd, bwd), 0.0)), dtype=np.float64)


def time_law(
    path_xy_m: FloatArray, phase: UInt8Array, config: TimeLawConfig, drone_id: int = LEADER_ID, plan_id: int = 0
) -> tuple[Trajectory, SmoothPath]:
    """Time-parameterise the path; returns the sampled trajectory and the smoothed path.

    Vectorised over the samples: each sample's path segment ``i`` comes from one search
    of the nodes' times in the sample times, and since ``s(t)`` stays within segment
    ``i`` the position, tangent and curvature are interpolated on that segment directly.
    """
    sp = smooth_path(path_xy_m, phase, config)
    v = speed_profile(sp, config)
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

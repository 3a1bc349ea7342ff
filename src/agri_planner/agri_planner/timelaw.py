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
from agri_common.types import FloatArray, Phase, UInt8Array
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


def smooth_path(path_xy_m: FloatArray, phase: UInt8Array, config: TimeLawConfig) -> SmoothPath:
    """Resample ``path_xy_m`` (M, 2) by arc length, smooth it, and compute its geometry.

    ``phase`` (M - 1,) is the phase of each segment of the input polyline.
    """
    p = np.asarray(path_xy_m, dtype=np.float64)
    ph = np.asarray(phase, dtype=np.uint8)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2 or ph.shape != (len(p) - 1,):
        raise PlannerError(f"path must be (M >= 2, 2) with M - 1 phases, got {p.shape} and {ph.shape}")
    seg = np.hypot(*np.diff(p, axis=0).T)
    keep = np.concatenate([[True], seg > 1e-12])
    p, ph = p[keep], ph[keep[1:]]
    s_in = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(p, axis=0).T))])
    total = float(s_in[-1])
    if total <= 0:
        raise PlannerError("path has zero length")
    n = max(2, math.ceil(total / config.resample_m) + 1)
    s_u = np.linspace(0.0, total, n)
    xy = np.column_stack([np.interp(s_u, s_in, p[:, 0]), np.interp(s_u, s_in, p[:, 1])])
    seg_idx = np.clip(np.searchsorted(s_in, s_u, side="right") - 1, 0, len(ph) - 1)
    phases = ph[seg_idx]
    xy = _gaussian_smooth(xy, config.smoothing_m / (total / (n - 1)))
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    s = np.maximum.accumulate(s + np.arange(n) * 1e-12)
    dx, dy = np.gradient(xy[:, 0], s), np.gradient(xy[:, 1], s)
    norm = np.hypot(dx, dy)
    norm[norm == 0] = 1.0
    tx, ty = dx / norm, dy / norm
    ddx, ddy = np.gradient(tx, s), np.gradient(ty, s)
    kappa = tx * ddy - ty * ddx
    return SmoothPath(xy, s, np.column_stack([tx, ty]), kappa, phases)


def speed_profile(sp: SmoothPath, config: TimeLawConfig) -> FloatArray:
    """Speed (N,) along ``sp`` within the speed and acceleration bounds, 0 at both ends."""
    k = np.abs(sp.curvature_1pm)
    # The curvature between two points is interpolated, so cap each point by its neighbours' too.
    k_near = np.maximum(k, np.maximum(np.concatenate([k[1:], k[-1:]]), np.concatenate([k[:1], k[:-1]])))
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
    """Time-parameterise the path; returns the sampled trajectory and the smoothed path."""
    sp = smooth_path(path_xy_m, phase, config)
    v = speed_profile(sp, config)
    ds = np.diff(sp.s_m)
    dt_seg = 2.0 * ds / np.maximum(v[:-1] + v[1:], 1e-12)
    t_nodes = np.concatenate([[0.0], np.cumsum(dt_seg)])
    acc_seg = (v[1:] ** 2 - v[:-1] ** 2) / (2.0 * np.maximum(ds, 1e-12))
    duration = float(t_nodes[-1])
    t = np.arange(0.0, duration, config.dt_s)
    if duration - t[-1] > 1e-9:
        t = np.append(t, duration)
    i = np.clip(np.searchsorted(t_nodes, t, side="right") - 1, 0, len(ds) - 1)
    tau = t - t_nodes[i]
    a_t = acc_seg[i]
    speed = np.maximum(v[i] + a_t * tau, 0.0)
    s_t = np.minimum(sp.s_m[i] + v[i] * tau + 0.5 * a_t * tau * tau, sp.s_m[i + 1])
    x = np.interp(s_t, sp.s_m, sp.xy_m[:, 0])
    y = np.interp(s_t, sp.s_m, sp.xy_m[:, 1])
    tx = np.interp(s_t, sp.s_m, sp.tangent[:, 0])
    ty = np.interp(s_t, sp.s_m, sp.tangent[:, 1])
    tn = np.hypot(tx, ty)
    tx, ty = tx / tn, ty / tn
    kappa = np.interp(s_t, sp.s_m, sp.curvature_1pm)
    a_n = speed * speed * kappa
    yaw = np.unwrap(np.arctan2(ty, tx))
    n = len(t)
    z = np.full(n, config.altitude_m)
    zeros = np.zeros(n)
    ph = sp.phase[np.clip(np.searchsorted(sp.s_m, s_t, side="right") - 1, 0, len(sp.phase) - 1)]
    traj = Trajectory(
        t_s=t,
        position_m=np.column_stack([x, y, z]),
        velocity_mps=np.column_stack([speed * tx, speed * ty, zeros]),
        acceleration_mps2=np.column_stack([a_t * tx - a_n * ty, a_t * ty + a_n * tx, zeros]),
        yaw_rad=yaw,
        yaw_rate_radps=speed * kappa,
        spray=ph == Phase.SPRAY,
        phase=ph,
        drone_id=drone_id,
        plan_id=plan_id,
    )
    return traj, sp

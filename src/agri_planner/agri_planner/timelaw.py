"""Time law: a geometric leader path to a sampled :class:`Trajectory` (ENU, SI).

1. The polyline is resampled every ``resample_m`` of arc length and smoothed by a
   Gaussian of ``smoothing_m`` (standard deviation along the arc). The ends are padded
   by point reflection, so straight lines and both end points are preserved exactly.
2. Curvature ``kappa`` comes from the smoothed path. The speed is capped by the cruise
   speed (the turn speed on TURN points, when set) and by the centripetal limit
   ``v^2 |kappa| <= a_n``; a forward and a backward
   pass bound the tangential acceleration by ``a_t``, both ends at rest. The total
   acceleration stays within ``accel_mps2`` because ``a_t = a_n = accel_mps2 / sqrt(2)``
   (``sqrt(a_t^2 + a_n^2) = accel_mps2``). Between resampled points the tangential
   acceleration is constant, so ``s(t)`` is exact piecewise-quadratic.
3. The trajectory is sampled every ``dt_s`` (100 Hz default, the control rate) with
   position, velocity ``v T``, acceleration ``a_t T + v^2 kappa N``, yaw = the path
   heading (unwrapped) and yaw rate ``v kappa``, at a constant altitude.

Each sample carries the phase of its path vertex (SPRAY on passes, TURN in turns);
the spray set-point is on exactly on SPRAY samples.

The law runs as compiled numba kernels (:mod:`agri_planner.timelaw_kernels`, about
0.2 ms for the paper field's 14,000 samples); :mod:`agri_planner.timelaw_numpy` is the
same law in vectorised numpy, the reference the tests hold the kernels to (1e-9 m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agri_common.trajectory import LEADER_ID, Trajectory
from agri_common.types import FloatArray, Phase, UInt8Array
from agri_planner import timelaw_kernels as _kernels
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
        turn_speed_mps: speed cap in the turns (m/s); 0 (the default): the cruise speed.
            In the paper's rigid (world-frame) formation the drones fly their turns in
            trail, one lane spacing apart along the same shape; a drone running ``tau`` late
            closes on its neighbour by ``v tau``, so the turn speed bounds that closing
            (``(spacing - separation) / tau``: 2 m/s for 6 m lanes, 4 m and 1 s).
        turn_cap_from_deg: the turn speed cap applies only on TURN points heading more than
            this far (deg) from the passes; 0 (the default): on every TURN point. Where the
            heading is within ``acos(separation / spacing)`` of the passes (48 deg for 6 m
            lanes and 4 m), neighbours' lines are the separation apart across the heading,
            and no lateness closes them.
    """

    speed_mps: float = 4.0
    accel_mps2: float = 2.0
    dt_s: float = 0.01
    altitude_m: float = 5.0
    resample_m: float = 0.1
    smoothing_m: float = 1.0
    turn_speed_mps: float = 0.0
    turn_cap_from_deg: float = 0.0

    def __post_init__(self) -> None:
        for name in ("speed_mps", "accel_mps2", "dt_s", "altitude_m", "resample_m"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not (math.isfinite(v) and v > 0):
                raise PlannerConfigError(f"{name} must be finite and > 0, got {v!r}")
        if not (math.isfinite(self.smoothing_m) and self.smoothing_m >= 0):
            raise PlannerConfigError(f"smoothing_m must be finite and >= 0, got {self.smoothing_m!r}")
        if not (math.isfinite(self.turn_speed_mps) and self.turn_speed_mps >= 0):
            raise PlannerConfigError(f"turn_speed_mps must be finite and >= 0 (0: the cruise speed), "
                                     f"got {self.turn_speed_mps!r}")
        if not (math.isfinite(self.turn_cap_from_deg) and 0.0 <= self.turn_cap_from_deg < 90.0):
            raise PlannerConfigError(f"turn_cap_from_deg must be in [0, 90), got {self.turn_cap_from_deg!r}")

    @property
    def turn_cap_mps(self) -> float:
        """Speed cap in the turns (m/s): the turn speed when set, never above the cruise speed."""
        return self.speed_mps if self.turn_speed_mps == 0 else min(self.turn_speed_mps, self.speed_mps)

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


def checked_path(path_xy_m: FloatArray, phase: UInt8Array) -> tuple[FloatArray, UInt8Array]:
    """The path (M >= 2, 2) and its M - 1 phases as contiguous arrays, or PlannerError."""
    p = np.ascontiguousarray(path_xy_m, dtype=np.float64)
    ph = np.ascontiguousarray(phase, dtype=np.uint8)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2 or ph.shape != (len(p) - 1,):
        raise PlannerError(f"path must be (M >= 2, 2) with M - 1 phases, got {p.shape} and {ph.shape}")
    return p, ph


def smooth_path(path_xy_m: FloatArray, phase: UInt8Array, config: TimeLawConfig) -> SmoothPath:
    """Resample ``path_xy_m`` (M, 2) by arc length, smooth it, and compute its geometry.

    ``phase`` (M - 1,) is the phase of each segment of the input polyline.
    """
    p, ph = checked_path(path_xy_m, phase)
    raw, phases, runs, total = _kernels.resample_kernel(p, ph, config.resample_m)
    n = len(raw)
    if n == 0:
        raise PlannerError("path has zero length")
    xy = np.empty((n, 2))
    _kernels.smooth_kernel(raw, runs, config.smoothing_m / (total / (n - 1)), xy)
    s = np.empty(n)
    tangent = np.empty((n, 2))
    kappa = np.empty(n)
    _kernels.geometry_kernel(xy, s, tangent, kappa)
    return SmoothPath(xy, s, tangent, kappa, phases)


def pass_axis(sp: SmoothPath) -> FloatArray | None:
    """Unit direction (either sense) of the passes: the axial mean of the SPRAY points' tangents
    (None without any)."""
    t = sp.tangent[sp.phase == int(Phase.SPRAY)]
    if t.shape[0] == 0:
        return None
    ang = np.arctan2(t[:, 1], t[:, 0])
    mean2 = math.atan2(float(np.sum(np.sin(2.0 * ang))), float(np.sum(np.cos(2.0 * ang))))
    return np.array([math.cos(0.5 * mean2), math.sin(0.5 * mean2)])


def speed_caps2(sp: SmoothPath, config: TimeLawConfig) -> FloatArray:
    """(N,) squared speed cap of each point (m^2/s^2): the cruise speed, the turn cap on the TURN
    points (those heading more than ``turn_cap_from_deg`` from the passes, when set)."""
    capped = sp.phase == int(Phase.TURN)
    axis = pass_axis(sp) if config.turn_cap_from_deg > 0.0 else None
    if axis is not None:
        capped &= np.abs(sp.tangent @ axis) < math.cos(math.radians(config.turn_cap_from_deg))
    return np.where(capped, config.turn_cap_mps**2, config.speed_mps**2)


def speed_profile(sp: SmoothPath, config: TimeLawConfig) -> FloatArray:
    """Speed (N,) along ``sp`` within the speed and acceleration bounds, 0 at both ends."""
    return _kernels.speed_profile_kernel(
        sp.s_m, sp.curvature_1pm, speed_caps2(sp, config), config.normal_accel_mps2,
        2.0 * config.tangential_accel_mps2,
    )


def time_law(
    path_xy_m: FloatArray, phase: UInt8Array, config: TimeLawConfig, drone_id: int = LEADER_ID, plan_id: int = 0
) -> tuple[Trajectory, SmoothPath]:
    """Time-parameterise the path; returns the sampled trajectory and the smoothed path."""
    sp = smooth_path(path_xy_m, phase, config)
    v = speed_profile(sp, config)
    t_nodes = _kernels.node_times(sp.s_m, v)
    duration = float(t_nodes[-1])
    m = math.ceil(duration / config.dt_s)  # len(np.arange(0, duration, dt))
    n = m + 1 if duration - (m - 1) * config.dt_s > 1e-9 else m
    # One buffer for the float samples (structure of arrays): one allocation, not eight.
    buf = np.empty(13 * n)
    t, yaw, yaw_rate, head_y = buf[:n], buf[n : 2 * n], buf[2 * n : 3 * n], buf[3 * n : 4 * n]
    pos, vel, acc = (buf[k * n : (k + 3) * n].reshape(n, 3) for k in (4, 7, 10))
    ph, spray = np.empty(n, dtype=np.uint8), np.empty(n, dtype=np.bool_)
    _kernels.sample_times(t, config.dt_s, duration)
    _kernels.sample_kernel(
        t, t_nodes, sp.s_m, v, sp.xy_m, sp.tangent, sp.curvature_1pm, sp.phase, config.altitude_m, int(Phase.SPRAY),
        pos, vel, acc, yaw, head_y, yaw_rate, ph, spray,
    )
    np.arctan2(head_y, yaw, out=yaw)
    _kernels.unwrap_kernel(yaw)
    traj = Trajectory(
        t_s=t,
        position_m=pos,
        velocity_mps=vel,
        acceleration_mps2=acc,
        yaw_rad=yaw,
        yaw_rate_radps=yaw_rate,
        spray=spray,
        phase=ph,
        drone_id=drone_id,
        plan_id=plan_id,
    )
    return traj, sp

"""A stand-in leader plan: straight boustrophedon passes with stop-and-shift turns.

Used by the tests and, until the planner's route is available, by the benchmark.
Passes run along x across the whole field (from rest at one boundary to rest at the
other, spray on, trapezoidal speed), the turn between two passes shifts the
formation by the pass spacing along y with the spray off, turning the heading by
pi. It is not the planner: it does not avoid obstacles (the leader lanes of the
paper's field are clear of them) and only handles rectangles aligned with x.
"""

from __future__ import annotations

import numpy as np

from agri_common.trajectory import Trajectory
from agri_common.types import FloatArray, Phase
from agri_formation.mission import progress_profile


def _leg(a: FloatArray, b: FloatArray, speed: float, accel: float, dt: float) -> FloatArray:
    lam = progress_profile(float(np.linalg.norm(b - a)), speed, accel, dt)
    return a[None, :] + lam[:, None] * (b - a)[None, :]


def boustrophedon_leader(
    x_range_m: tuple[float, float], lanes_y_m: tuple[float, ...], *, altitude_m: float = 5.0,
    speed_mps: float = 4.0, accel_mps2: float = 2.0, dt_s: float = 0.01, plan_id: int = 1,
) -> Trajectory:
    """Leader trajectory over passes at ``lanes_y_m`` between ``x_range_m`` (ENU, m)."""
    x0, x1 = x_range_m
    pts = [np.array([x0, lanes_y_m[0]])]
    phase = [int(Phase.SPRAY)]
    yaw = [0.0]
    for k, y in enumerate(lanes_y_m):
        xs, xe = (x0, x1) if k % 2 == 0 else (x1, x0)
        heading = 0.0 if k % 2 == 0 else np.pi
        if k > 0:
            a, b = pts[-1], np.array([xs, y])
            lam = progress_profile(float(np.linalg.norm(b - a)), speed_mps, accel_mps2, dt_s)
            seg = a[None, :] + lam[:, None] * (b - a)[None, :]
            pts.extend(seg)
            phase.extend([int(Phase.TURN)] * len(seg))
            prev = yaw[-1]
            yaw.extend((prev + lam * (heading - prev)).tolist())  # turns as it shifts, at rest at both ends
        seg = _leg(pts[-1], np.array([xe, y]), speed_mps, accel_mps2, dt_s)
        pts.extend(seg)
        phase.extend([int(Phase.SPRAY)] * len(seg))
        yaw.extend([heading] * len(seg))
    xy = np.array(pts)
    n = xy.shape[0]
    t = np.arange(n, dtype=np.float64) * dt_s
    pos = np.column_stack([xy, np.full(n, altitude_m)])
    vel = np.gradient(pos, t, axis=0)
    acc = np.gradient(vel, t, axis=0)
    ph = np.array(phase, dtype=np.uint8)
    yaw_a = np.array(yaw)
    return Trajectory(
        t_s=t, position_m=pos, velocity_mps=vel, acceleration_mps2=acc, yaw_rad=yaw_a,
        yaw_rate_radps=np.gradient(yaw_a, t), spray=ph == int(Phase.SPRAY), phase=ph, plan_id=plan_id,
    )

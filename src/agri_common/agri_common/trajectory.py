"""Time-sampled trajectories (ENU world frame, SI units).

A :class:`Trajectory` is the core form of ``agri_msgs/Trajectory``: sample times
and, per sample, position, velocity, acceleration, yaw, yaw rate, the spray
set-point and the mission phase. It is immutable and validated on construction.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from agri_common.errors import TrajectoryError
from agri_common.types import BoolArray, FloatArray, Phase, ReferencePoint, UInt8Array

_PHASES = {int(p): p for p in Phase}

LEADER_ID = 0xFFFFFFFF
"""drone_id of the formation leader's trajectory (agri_msgs/Trajectory.LEADER_ID)."""


@dataclass(frozen=True)
class Trajectory:
    """A sampled trajectory of one drone.

    Attributes:
        t_s: (N,) sample times from the trajectory start, strictly increasing (s).
        position_m: (N, 3) ENU positions (m).
        velocity_mps: (N, 3) ENU velocities (m/s).
        acceleration_mps2: (N, 3) ENU accelerations (m/s^2).
        yaw_rad: (N,) heading, counter-clockwise from +x (rad).
        yaw_rate_radps: (N,) heading rate (rad/s).
        spray: (N,) spray valve set-point.
        phase: (N,) mission phase (:class:`Phase` values).
        drone_id: 0-based drone index, or LEADER_ID.
        plan_id: identifier of the plan this trajectory belongs to.
    """

    t_s: FloatArray
    position_m: FloatArray
    velocity_mps: FloatArray
    acceleration_mps2: FloatArray
    yaw_rad: FloatArray
    yaw_rate_radps: FloatArray
    spray: BoolArray
    phase: UInt8Array
    drone_id: int = LEADER_ID
    plan_id: int = 0
    _pva: FloatArray = field(init=False, repr=False, compare=False)
    _t_list: list[float] = field(init=False, repr=False, compare=False)
    _yaw_list: list[float] = field(init=False, repr=False, compare=False)
    _yaw_rate_list: list[float] = field(init=False, repr=False, compare=False)
    _spray_list: list[bool] = field(init=False, repr=False, compare=False)
    _phase_list: list[Phase] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        t = np.ascontiguousarray(self.t_s, dtype=np.float64).reshape(-1)
        n = t.shape[0]
        if n == 0:
            raise TrajectoryError("trajectory is empty")
        arrays: dict[str, np.ndarray[Any, Any]] = {"t_s": t}
        for name in ("position_m", "velocity_mps", "acceleration_mps2"):
            a = np.ascontiguousarray(getattr(self, name), dtype=np.float64)
            if a.shape != (n, 3):
                raise TrajectoryError(f"{name} must have shape ({n}, 3), got {a.shape}")
            arrays[name] = a
        for name in ("yaw_rad", "yaw_rate_radps"):
            a = np.ascontiguousarray(getattr(self, name), dtype=np.float64).reshape(-1)
            if a.shape != (n,):
                raise TrajectoryError(f"{name} must have shape ({n},), got {a.shape}")
            arrays[name] = a
        for name, a in arrays.items():
            if not np.all(np.isfinite(a)):
                raise TrajectoryError(f"trajectory {name} contains NaN or inf")
        if n > 1 and not np.all(np.diff(t) > 0.0):
            raise TrajectoryError("trajectory time does not strictly increase")
        spray = np.ascontiguousarray(self.spray, dtype=np.bool_).reshape(-1)
        phase = np.ascontiguousarray(self.phase, dtype=np.uint8).reshape(-1)
        if spray.shape != (n,) or phase.shape != (n,):
            raise TrajectoryError(f"spray and phase must have shape ({n},)")
        arrays["spray"] = spray
        arrays["phase"] = phase
        for name, a in arrays.items():
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        # Lookup tables for sample(), the controllers' per-step hot path: bisect on a
        # list and one interpolation of a stacked (N, 9) row cost a fraction of
        # numpy's scalar searchsorted and three separate interpolations.
        pva = np.concatenate([arrays["position_m"], arrays["velocity_mps"], arrays["acceleration_mps2"]], axis=1)
        pva.setflags(write=False)
        object.__setattr__(self, "_pva", pva)
        object.__setattr__(self, "_t_list", t.tolist())
        object.__setattr__(self, "_yaw_list", arrays["yaw_rad"].tolist())
        object.__setattr__(self, "_yaw_rate_list", arrays["yaw_rate_radps"].tolist())
        object.__setattr__(self, "_spray_list", spray.tolist())
        object.__setattr__(self, "_phase_list", [_PHASES.get(int(v), Phase.IDLE) for v in phase.tolist()])

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.t_s.shape[0])

    @property
    def duration_s(self) -> float:
        """Time of the last sample (s)."""
        return float(self.t_s[-1])

    def path_length_m(self) -> float:
        """Length of the polyline through the sample positions (m)."""
        return float(np.sum(np.linalg.norm(np.diff(self.position_m, axis=0), axis=1)))

    def index_at(self, t_s: float) -> int:
        """Index of the last sample at or before ``t_s`` (clamped to the ends)."""
        i = bisect.bisect_right(self._t_list, t_s) - 1
        return min(max(i, 0), self.n - 1)

    def sample(self, t_s: float) -> ReferencePoint:
        """Reference at time ``t_s``, linearly interpolated; held at the ends.

        Past the end the last position is held with zero velocity and
        acceleration and the spray off; before the start the first point is held.
        Yaw is interpolated the short way round. Spray and phase are those of the
        sample at or before ``t_s``.
        """
        t = self._t_list
        n = len(t)
        if t_s >= t[-1]:
            return ReferencePoint(
                position_m=self.position_m[-1].copy(),
                yaw_rad=self._yaw_list[-1],
                spray=False,
                phase=self._phase_list[-1],
            )
        if t_s <= t[0]:
            i, w = 0, 0.0
        else:
            i = bisect.bisect_right(t, t_s) - 1
            w = (t_s - t[i]) / (t[i + 1] - t[i])
        j = min(i + 1, n - 1)
        a = self._pva[i]
        row = a + w * (self._pva[j] - a)
        yaw0 = self._yaw_list[i]
        dyaw = (self._yaw_list[j] - yaw0 + math.pi) % (2.0 * math.pi) - math.pi
        yr0 = self._yaw_rate_list[i]
        return ReferencePoint(
            position_m=row[0:3],
            velocity_mps=row[3:6],
            acceleration_mps2=row[6:9],
            yaw_rad=yaw0 + w * dyaw,
            yaw_rate_radps=yr0 + w * (self._yaw_rate_list[j] - yr0),
            spray=self._spray_list[i],
            phase=self._phase_list[i],
        )

    def with_ids(self, drone_id: int, plan_id: int | None = None) -> Trajectory:
        """A copy with another drone_id (and plan_id)."""
        return Trajectory(
            t_s=self.t_s, position_m=self.position_m, velocity_mps=self.velocity_mps,
            acceleration_mps2=self.acceleration_mps2, yaw_rad=self.yaw_rad,
            yaw_rate_radps=self.yaw_rate_radps, spray=self.spray, phase=self.phase,
            drone_id=drone_id, plan_id=self.plan_id if plan_id is None else plan_id,
        )

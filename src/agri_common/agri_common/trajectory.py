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

_PHASE_TABLE = [Phase(v) if v in Phase._value2member_map_ else Phase.IDLE for v in range(256)]


@dataclass(frozen=True)
class _Lookup:
    """Python-list copies of a trajectory's samples for fast scalar sampling."""

    pva: FloatArray
    t: list[float]
    yaw: list[float]
    yaw_rate: list[float]
    spray: list[bool]
    phase: list[Phase]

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
    _lookup: _Lookup | None = field(init=False, repr=False, compare=False)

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
        object.__setattr__(self, "_lookup", None)

    def _tables(self) -> _Lookup:
        """Lookup tables for :meth:`sample`, built on first use.

        ``sample`` is the controllers' per-step hot path: bisect on a list and one
        interpolation of a stacked (N, 9) row cost a fraction of numpy's scalar
        searchsorted and three separate interpolations. Planning never samples, so
        the tables are built lazily and cost it nothing.
        """
        lookup = self._lookup
        if lookup is None:
            pva = np.concatenate([self.position_m, self.velocity_mps, self.acceleration_mps2], axis=1)
            lookup = _Lookup(
                pva=pva, t=self.t_s.tolist(), yaw=self.yaw_rad.tolist(), yaw_rate=self.yaw_rate_radps.tolist(),
                spray=self.spray.tolist(), phase=[_PHASE_TABLE[v] for v in self.phase.tolist()],
            )
            object.__setattr__(self, "_lookup", lookup)
        return lookup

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
        i = bisect.bisect_right(self._tables().t, t_s) - 1
        return min(max(i, 0), self.n - 1)

    def sample(self, t_s: float) -> ReferencePoint:
        """Reference at time ``t_s``, linearly interpolated; held at the ends.

        Past the end the last position is held with zero velocity and
        acceleration and the spray off; before the start the first point is held.
        Yaw is interpolated the short way round. Spray and phase are those of the
        sample at or before ``t_s``. A NaN time raises TrajectoryError.
        """
        if math.isnan(t_s):  # every comparison below would be False
            raise TrajectoryError("cannot sample a trajectory at t_s = NaN")
        lk = self._tables()
        t = lk.t
        n = len(t)
        if t_s >= t[-1]:
            return ReferencePoint(
                position_m=self.position_m[-1].copy(),
                yaw_rad=lk.yaw[-1],
                spray=False,
                phase=lk.phase[-1],
            )
        if t_s <= t[0]:
            i, w = 0, 0.0
        else:
            i = bisect.bisect_right(t, t_s) - 1
            w = (t_s - t[i]) / (t[i + 1] - t[i])
        j = min(i + 1, n - 1)
        a = lk.pva[i]
        row = a + w * (lk.pva[j] - a)
        yaw0 = lk.yaw[i]
        dyaw = (lk.yaw[j] - yaw0 + math.pi) % (2.0 * math.pi) - math.pi
        yr0 = lk.yaw_rate[i]
        return ReferencePoint(
            position_m=row[0:3],
            velocity_mps=row[3:6],
            acceleration_mps2=row[6:9],
            yaw_rad=yaw0 + w * dyaw,
            yaw_rate_radps=yr0 + w * (lk.yaw_rate[j] - yr0),
            spray=lk.spray[i],
            phase=lk.phase[i],
        )

    def with_ids(self, drone_id: int, plan_id: int | None = None) -> Trajectory:
        """A copy with another drone_id (and plan_id)."""
        return Trajectory(
            t_s=self.t_s, position_m=self.position_m, velocity_mps=self.velocity_mps,
            acceleration_mps2=self.acceleration_mps2, yaw_rad=self.yaw_rad,
            yaw_rate_radps=self.yaw_rate_radps, spray=self.spray, phase=self.phase,
            drone_id=drone_id, plan_id=self.plan_id if plan_id is None else plan_id,
        )

"""Mission metrics from state series and references (ROS-free, numpy).

- Tracking error: at each state time t the 3-D distance between the state
  position and the active reference sampled at ``t - t0`` (linear interpolation,
  as :meth:`Trajectory.sample`). Samples before the first reference starts, past
  a reference's end, and in TAKEOFF or LANDING phases are excluded.
- Separation: 3-D distance between every pair of drones at the state times they
  share, while both are airborne (not ``landed``).
- Obstacle clearance: horizontal distance to the nearest keep-out surface
  (R0 + margin, obstacles are vertical cylinders); negative inside.
- Keep-out entries: per drone and obstacle, the number of times the drone goes
  from outside to inside the keep-out disc (a series starting inside counts 1).
- Operation time per drone: from its reference's start to the end of its flight:
  the last airborne state when it ends landed, else the reference's end (capped
  at its last state).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import shapely

from agri_analysis.mission_data import DroneSeries, ReferenceSegment
from agri_common.field import Field
from agri_common.trajectory import Trajectory
from agri_common.types import BoolArray, FloatArray, Phase, UInt8Array

EXCLUDED_PHASES = (Phase.TAKEOFF, Phase.LANDING)
"""Reference phases left out of tracking-error metrics (ARCHITECTURE.md)."""


def sample_positions(traj: Trajectory, t_s: FloatArray) -> tuple[FloatArray, UInt8Array, BoolArray]:
    """Positions (N, 3), phases (N,) and in-range flags (N,) of ``traj`` at times ``t_s``.

    Linear interpolation between samples, the phase of the sample at or before t,
    like :meth:`Trajectory.sample`; ``in_range`` is ``0 <= t <= duration``.
    """
    t = np.asarray(t_s, dtype=np.float64)
    pos = np.stack([np.interp(t, traj.t_s, traj.position_m[:, k]) for k in range(3)], axis=-1)
    idx = np.clip(np.searchsorted(traj.t_s, t, side="right") - 1, 0, traj.n - 1)
    phase = traj.phase[idx]
    in_range = (t >= traj.t_s[0]) & (t <= traj.t_s[-1])
    return pos, phase, in_range


@dataclass(frozen=True)
class TrackingError:
    """Tracking error of one drone at its state times (NaN where excluded)."""

    t_s: FloatArray
    error_m: FloatArray

    @property
    def valid(self) -> BoolArray:
        """Samples that count."""
        return np.isfinite(self.error_m)

    @property
    def max_m(self) -> float:
        """Largest error (m); NaN without valid samples."""
        e = self.error_m[self.valid]
        return float(e.max()) if e.size else float("nan")

    @property
    def rms_m(self) -> float:
        """Root-mean-square error (m); NaN without valid samples."""
        e = self.error_m[self.valid]
        return float(np.sqrt(np.mean(e * e))) if e.size else float("nan")


def tracking_error(series: DroneSeries, segments: tuple[ReferenceSegment, ...]) -> TrackingError:
    """State vs reference at the same time; see the module docstring."""
    err = np.full(series.n, np.nan)
    starts = [s.t0_s for s in segments] + [np.inf]
    for seg, t_next in zip(segments, starts[1:], strict=True):
        sel = (series.t_s >= seg.t0_s) & (series.t_s < t_next)
        if not np.any(sel):
            continue
        ref, phase, in_range = sample_positions(seg.trajectory, series.t_s[sel] - seg.t0_s)
        d = np.linalg.norm(series.position_m[sel] - ref, axis=1)
        keep = in_range & ~np.isin(phase, [int(p) for p in EXCLUDED_PHASES])
        err[np.flatnonzero(sel)[keep]] = d[keep]
    return TrackingError(series.t_s, err)


@dataclass(frozen=True)
class Separation:
    """Closest approach of two drones."""

    min_m: float
    drone_a: int
    drone_b: int
    t_s: float


def min_separation(drones: tuple[DroneSeries, ...]) -> Separation:
    """Minimum airborne inter-drone distance over shared state times (inf if none)."""
    best = Separation(float("inf"), -1, -1, float("nan"))
    for a, b in itertools.combinations(drones, 2):
        ta = np.round(a.t_s * 1e6).astype(np.int64)
        tb = np.round(b.t_s * 1e6).astype(np.int64)
        _, ia, ib = np.intersect1d(ta, tb, assume_unique=False, return_indices=True)
        air = ~a.landed[ia] & ~b.landed[ib]
        if not np.any(air):
            continue
        d = np.linalg.norm(a.position_m[ia[air]] - b.position_m[ib[air]], axis=1)
        k = int(np.argmin(d))
        if d[k] < best.min_m:
            best = Separation(float(d[k]), a.drone_id, b.drone_id, float(a.t_s[ia[air]][k]))
    return best


def min_keepout_clearance_m(field: Field, series: DroneSeries) -> float:
    """Smallest horizontal distance to a keep-out surface (m); +inf without obstacles."""
    if series.n == 0:
        return float("inf")
    return float(np.min(field.clearance_m(series.position_m[:, :2])))


def keepout_entries(field: Field, series: DroneSeries) -> int:
    """Number of entries into any keep-out disc (see the module docstring)."""
    total = 0
    xy = series.position_m[:, :2]
    for ob in field.obstacles:
        inside = np.linalg.norm(xy - ob.center, axis=1) < field.keepout_radius_m(ob)
        if inside.size:
            total += int(inside[0]) + int(np.count_nonzero(inside[1:] & ~inside[:-1]))
    return total


def spray_outside_samples(field: Field, series: DroneSeries) -> int:
    """Number of states spraying with the ground projection outside the field (boundary is inside)."""
    on = series.spraying
    if not np.any(on):
        return 0
    xy = series.position_m[on, :2]
    return int(np.count_nonzero(~shapely.intersects_xy(field.boundary, xy[:, 0], xy[:, 1])))


def operation_interval_s(series: DroneSeries, segments: tuple[ReferenceSegment, ...]) -> tuple[float, float]:
    """(start, end) of the drone's mission (s); see the module docstring."""
    if series.n == 0:
        return (float("nan"), float("nan"))
    if segments:
        start = segments[0].t0_s
        planned_end = segments[-1].t0_s + segments[-1].trajectory.duration_s
    else:
        start, planned_end = float(series.t_s[0]), float(series.t_s[-1])
    after = series.t_s >= start
    airborne = after & ~series.landed
    if series.landed[-1] and np.any(airborne):
        end = float(series.t_s[np.flatnonzero(airborne)[-1]])
    else:
        end = min(planned_end, float(series.t_s[-1]))
    return (start, max(end, start))

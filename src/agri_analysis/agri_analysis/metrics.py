"""Mission metrics from state series and references (ROS-free, numpy).

- Tracking error: at each state time t the 3-D distance between the state
  position and the active reference sampled at ``t - t0`` (linear interpolation,
  as :meth:`Trajectory.sample`). Samples before the first reference starts, past
  a reference's end, and in TAKEOFF or LANDING phases are excluded.
- Separation: 3-D distance between every pair of drones while both are airborne
  (not ``landed``), at each state time of one drone, with the other's position
  linearly interpolated between its two states around that time (exact where the
  times coincide, as in lockstep; MAVLink bridges stamp on their own clocks) when
  those are at most ``MAX_INTERP_GAP_S`` apart.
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
        ref, phase, in_range = sample_positions(seg.trajectory, seg.reference_times_s(series.t_s[sel]))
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


MAX_INTERP_GAP_S = 0.25
"""Separation: the other drone's position is interpolated only between states this close in time (s)."""


def _airborne_positions_at(b: DroneSeries, t_s: FloatArray) -> FloatArray:
    """``b``'s positions at ``t_s`` (linear between its states; see the module doc); NaN where unknown."""
    out = np.full((t_s.size, 3), np.nan)
    if b.n == 0:
        return out
    exact_us = np.round(b.t_s * 1e6).astype(np.int64)
    q_us = np.round(t_s * 1e6).astype(np.int64)
    lo = np.clip(np.searchsorted(exact_us, q_us, side="right") - 1, 0, b.n - 1)
    hi = np.minimum(lo + 1, b.n - 1)
    exact = exact_us[lo] == q_us
    span = b.t_s[hi] - b.t_s[lo]
    inside = (q_us >= exact_us[0]) & (q_us <= exact_us[-1])
    bracket = inside & (span > 0.0) & (span <= MAX_INTERP_GAP_S) & ~b.landed[lo] & ~b.landed[hi]
    w = np.where(bracket, (t_s - b.t_s[lo]) / np.where(span > 0.0, span, 1.0), 0.0)[:, None]
    interp = (1.0 - w) * b.position_m[lo] + w * b.position_m[hi]
    ok = (exact & ~b.landed[lo]) | (bracket & ~exact)
    out[ok] = np.where(exact[ok, None], b.position_m[lo[ok]], interp[ok])
    return out


def min_separation(drones: tuple[DroneSeries, ...]) -> Separation:
    """Minimum airborne inter-drone distance (see the module doc; inf if never both airborne)."""
    best = Separation(float("inf"), -1, -1, float("nan"))
    for a, b in itertools.combinations(drones, 2):
        air = ~a.landed
        if not np.any(air):
            continue
        pb = _airborne_positions_at(b, a.t_s[air])
        d = np.linalg.norm(a.position_m[air] - pb, axis=1)
        if not np.any(np.isfinite(d)):
            continue
        k = int(np.nanargmin(d))
        if d[k] < best.min_m:
            best = Separation(float(d[k]), a.drone_id, b.drone_id, float(a.t_s[air][k]))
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
        planned_end = segments[-1].end_s(float(series.t_s[-1]))
    else:
        start, planned_end = float(series.t_s[0]), float(series.t_s[-1])
    after = series.t_s >= start
    airborne = after & ~series.landed
    if series.landed[-1] and np.any(airborne):
        end = float(series.t_s[np.flatnonzero(airborne)[-1]])
    else:
        end = min(planned_end, float(series.t_s[-1]))
    return (start, max(end, start))

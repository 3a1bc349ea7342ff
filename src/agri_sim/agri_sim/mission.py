"""A simple stand-in of the paper's mission for the simulator's own benchmark and
tests (the real mission comes from agri_planner + agri_formation).

Drone i of n: home on a line south of the field, take-off to the spray altitude,
transit to its lane, three passes along x over the 150 m field (lanes 30 m apart,
drones ``spacing_m`` apart inside the formation, spray on), turns between passes
(spray off), return home and land. Piecewise-constant-velocity legs, sampled
every ``sample_dt_s``, with the phase of each leg.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from agri_common.trajectory import Trajectory
from agri_common.types import FloatArray, Phase
from agri_sim.errors import SimConfigError


@dataclass(frozen=True)
class MissionSpec:
    """Geometry and speeds of the stand-in mission (ENU, SI). Defaults: the paper's field."""

    field_length_m: float = 150.0
    pass_y_m: tuple[float, ...] = (15.0, 45.0, 75.0)
    spacing_m: float = 6.0
    altitude_m: float = 5.0
    cruise_mps: float = 4.0
    climb_mps: float = 1.0
    descent_mps: float = 0.5
    home_y_m: float = -10.0
    home_center_x_m: float = 15.0
    sample_dt_s: float = 0.1

    def __post_init__(self) -> None:
        for name in ("field_length_m", "spacing_m", "altitude_m", "cruise_mps", "climb_mps", "descent_mps",
                     "sample_dt_s"):
            if not getattr(self, name) > 0.0:
                raise SimConfigError(f"mission parameter {name}={getattr(self, name)!r} must be > 0")
        if not self.pass_y_m:
            raise SimConfigError("mission needs at least one pass")


def lane_offsets_m(n: int, spacing_m: float) -> FloatArray:
    """(n,) lateral offsets centred on zero: -12, -6, 0, 6, 12 for 5 drones at 6 m."""
    out: FloatArray = spacing_m * (np.arange(n, dtype=np.float64) - (n - 1) / 2.0)
    return out


def default_homes_m(n: int, spec: MissionSpec | None = None) -> FloatArray:
    """(n, 3) homes: a line at y = home_y_m, centred on home_center_x_m, on the ground."""
    s = spec if spec is not None else MissionSpec()
    homes = np.zeros((n, 3))
    homes[:, 0] = s.home_center_x_m + lane_offsets_m(n, s.spacing_m)
    homes[:, 1] = s.home_y_m
    return homes


def _legs_to_trajectory(
    start: npt.ArrayLike, legs: Sequence[tuple[FloatArray, float, Phase, bool]], dt_s: float, drone_id: int,
) -> Trajectory:
    t_all: list[FloatArray] = []
    p_all: list[FloatArray] = []
    v_all: list[FloatArray] = []
    ph_all: list[FloatArray] = []
    sp_all: list[FloatArray] = []
    p0 = np.asarray(start, dtype=np.float64)
    t0 = 0.0
    for target, speed, phase, spray in legs:
        d = target - p0
        length = float(np.linalg.norm(d))
        if length < 1e-9:
            continue
        duration = length / speed
        m = max(int(np.ceil(duration / dt_s)), 1)
        s = np.arange(m) / m
        t_all.append(t0 + s * duration)
        p_all.append(p0[None, :] + s[:, None] * d[None, :])
        v_all.append(np.repeat((d / duration)[None, :], m, axis=0))
        ph_all.append(np.full(m, int(phase)))
        sp_all.append(np.full(m, spray))
        p0, t0 = target, t0 + duration
    t_all.append(np.array([t0]))
    p_all.append(p0[None, :])
    v_all.append(np.zeros((1, 3)))
    ph_all.append(np.array([int(Phase.LANDED)]))
    sp_all.append(np.array([False]))
    pos = np.concatenate(p_all)
    n = pos.shape[0]
    return Trajectory(
        t_s=np.concatenate(t_all), position_m=pos, velocity_mps=np.concatenate(v_all),
        acceleration_mps2=np.zeros((n, 3)), yaw_rad=np.zeros(n), yaw_rate_radps=np.zeros(n),
        spray=np.concatenate(sp_all).astype(bool), phase=np.concatenate(ph_all).astype(np.uint8), drone_id=drone_id,
    )


def mission_trajectories(n: int, spec: MissionSpec | None = None) -> list[Trajectory]:
    """One reference per drone (see module doc); drone i starts at ``default_homes_m(n)[i]``."""
    s = spec if spec is not None else MissionSpec()
    homes = default_homes_m(n, s)
    offsets = lane_offsets_m(n, s.spacing_m)
    out = []
    for i in range(n):
        h = homes[i]
        z = s.altitude_m
        legs: list[tuple[FloatArray, float, Phase, bool]] = [
            (np.array([h[0], h[1], z]), s.climb_mps, Phase.TAKEOFF, False)
        ]
        x_start = 0.0
        for j, y_pass in enumerate(s.pass_y_m):
            x_end = s.field_length_m if j % 2 == 0 else 0.0
            y = y_pass + offsets[i]
            start = np.array([x_start, y, z])
            legs.append((start, s.cruise_mps, Phase.TRANSIT if j == 0 else Phase.TURN, False))
            legs.append((np.array([x_end, y, z]), s.cruise_mps, Phase.SPRAY, True))
            x_start = x_end
        legs.append((np.array([h[0], h[1], z]), s.cruise_mps, Phase.RETURN, False))
        legs.append((h.copy(), s.descent_mps, Phase.LANDING, False))
        out.append(_legs_to_trajectory(h, legs, s.sample_dt_s, i))
    return out


def sample_references(trajs: Sequence[Trajectory], t_s: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Vectorised sampling for the benchmark: (K, n, 7) [position, velocity, yaw] and (K, n) spray."""
    k, n = t_s.shape[0], len(trajs)
    ref = np.zeros((k, n, 7))
    spray = np.zeros((k, n), dtype=bool)
    for i, tr in enumerate(trajs):
        for a in range(3):
            ref[:, i, a] = np.interp(t_s, tr.t_s, tr.position_m[:, a])
        idx = np.clip(np.searchsorted(tr.t_s, t_s, side="right") - 1, 0, tr.n - 1)
        ref[:, i, 3:6] = np.where((t_s < tr.t_s[-1])[:, None], tr.velocity_mps[idx], 0.0)
        ref[:, i, 6] = tr.yaw_rad[idx]
        spray[:, i] = tr.spray[idx] & (t_s < tr.t_s[-1])
    return ref, spray

"""Time law of the formation: slow the whole formation near detours, resample at dt.

A detour is longer and more curved than the lane, so at the leader's pace a
detouring drone could exceed the speed limit or the acceleration budget. Instead of
letting it run ahead or lag (which breaks the equal-time separation argument of
:mod:`agri_formation.lateral`), the formation's clock is stretched where needed:
``dt = sigma(tau) dtau`` with ``sigma >= 1`` the largest of

- ``|dp_i/dtau| / v_max`` over the drones (speed), and
- ``sqrt(|d^2 (p_i - lane_i)/dtau^2| / a_max)`` (the detour's own acceleration),

smoothed by the same no-overshoot envelope, with a rate limit, so the slow-down
is gentle. All drones keep equal time samples; the leader's geometry is unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agri_common.trajectory import Trajectory
from agri_common.types import BoolArray, FloatArray, UInt8Array
from agri_formation.config import FormationConfig
from agri_formation.lateral import envelope

_ACCEL_SHARE = 0.9
"""Share of the acceleration budget a detour's own acceleration may take; the rest is
left to the clock's own slow-down and speed-up (``v dsigma/dt`` terms)."""


@dataclass(frozen=True)
class LeaderSamples:
    """The leader trajectory as plain arrays (ENU, SI); yaw unwrapped."""

    t_s: FloatArray
    xy_m: FloatArray
    z_m: FloatArray
    yaw_rad: FloatArray
    spray: BoolArray
    phase: UInt8Array

    @classmethod
    def from_trajectory(cls, traj: Trajectory) -> LeaderSamples:
        """Arrays of a core trajectory."""
        return cls(
            t_s=np.asarray(traj.t_s, dtype=np.float64), xy_m=np.array(traj.position_m[:, :2]),
            z_m=np.array(traj.position_m[:, 2]), yaw_rad=np.unwrap(traj.yaw_rad),
            spray=np.array(traj.spray), phase=np.array(traj.phase),
        )

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.t_s.shape[0])


def warp_factor(
    tau_s: FloatArray, positions_m: FloatArray, lanes_m: FloatArray, cfg: FormationConfig
) -> FloatArray:
    """(N,) clock stretch sigma >= 1 over the leader's time ``tau_s``.

    ``positions_m`` and ``lanes_m`` are (n, N, 2): the deformed paths and the rigid
    lanes, both sampled at ``tau_s``.
    """
    if tau_s.shape[0] < 3:
        return np.ones_like(tau_s)
    vel = np.gradient(positions_m, tau_s, axis=1)
    speed = np.linalg.norm(vel, axis=2).max(axis=0)
    dev = positions_m - lanes_m
    acc = np.gradient(np.gradient(dev, tau_s, axis=1), tau_s, axis=1)
    acc_n = np.linalg.norm(acc, axis=2).max(axis=0) / _ACCEL_SHARE
    need = np.maximum.reduce([
        np.ones_like(tau_s), speed / cfg.max_speed_mps, np.sqrt(acc_n / cfg.max_accel_mps2)
    ])
    excess = np.where(need > 1.0 + 1e-9, need - 1.0, 0.0)
    return 1.0 + envelope(excess, tau_s, cfg.warp_rate_per_s, cfg.warp_width_s)


def retime(leader: LeaderSamples, sigma: FloatArray, dt_s: float) -> tuple[LeaderSamples, FloatArray]:
    """Resample the leader at uniform ``dt_s`` of the stretched clock (ending on a sample).

    Returns the resampled leader (its ``t_s`` the new times from 0) and, per new
    sample, the leader time ``tau`` it came from.
    """
    tau = leader.t_s
    t_new = np.concatenate(([0.0], np.cumsum(0.5 * (sigma[1:] + sigma[:-1]) * np.diff(tau))))
    total = float(t_new[-1])
    # A whole number of samples: the stretched clock is slowed by < dt / total to end on one.
    m = max(int(np.ceil(total / dt_s - 1e-9)), 1)
    grid = np.arange(m + 1, dtype=np.float64) * dt_s
    tau_j = np.interp(grid * (total / (m * dt_s)), t_new, tau)
    idx = np.clip(np.searchsorted(tau, tau_j, side="right") - 1, 0, leader.n - 1)
    out = LeaderSamples(
        t_s=grid,
        xy_m=np.stack([np.interp(tau_j, tau, leader.xy_m[:, 0]), np.interp(tau_j, tau, leader.xy_m[:, 1])], axis=1),
        z_m=np.interp(tau_j, tau, leader.z_m), yaw_rad=np.interp(tau_j, tau, leader.yaw_rad),
        spray=leader.spray[idx], phase=leader.phase[idx],
    )
    return out, tau_j


def derivatives(t_s: FloatArray, positions_m: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Velocity and acceleration (n, N, 3) by second-order finite differences."""
    if t_s.shape[0] < 3:
        z = np.zeros_like(positions_m)
        return z, z.copy()
    vel = np.gradient(positions_m, t_s, axis=1)
    acc = np.gradient(vel, t_s, axis=1)
    return vel, acc

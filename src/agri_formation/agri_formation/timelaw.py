"""Time law of the formation: slow the whole formation near detours, resample at dt.

A detour is longer and more curved than the lane, so at the leader's pace a
detouring drone could exceed the speed limit or the acceleration budget. Instead of
letting it run ahead or lag (which breaks the equal-time separation argument of
:mod:`agri_formation.lateral`), the formation's clock is stretched where needed:
``dt = sigma(tau) dtau`` with ``sigma >= 1`` the largest of

- ``|dp_i/dtau| / v_max`` over the drones (speed), and
- ``sqrt(|d^2 p_i/dtau^2| / (0.9 a_max))`` where some drone moves relative to the
  leader (a detour, or its lane turning with the heading in the path frame); 10 % of
  the budget is left to the clock's own slow-down and speed-up,

smoothed by the same no-overshoot envelope, with a rate limit, so the slow-down
is gentle. All drones keep equal time samples; the leader's geometry is unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agri_common.trajectory import Trajectory
from agri_common.types import BoolArray, FloatArray, UInt8Array
from agri_formation.assemble_kernels import unwrap_kernel
from agri_formation.config import FormationConfig
from agri_formation.diff_kernels import derivatives_kernel, kinematics_kernel
from agri_formation.kernels import refine_excess_kernel, retime_kernel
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
        yaw = np.empty(traj.yaw_rad.shape[0])
        if not unwrap_kernel(np.ascontiguousarray(traj.yaw_rad, dtype=np.float64), yaw):
            yaw = np.unwrap(traj.yaw_rad)
        return cls(
            t_s=np.asarray(traj.t_s, dtype=np.float64), xy_m=np.array(traj.position_m[:, :2]),
            z_m=np.array(traj.position_m[:, 2]), yaw_rad=yaw,
            spray=np.array(traj.spray), phase=np.array(traj.phase),
        )

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.t_s.shape[0])


def kinematics(
    t_s: FloatArray, positions_m: FloatArray, leader_xy_m: FloatArray, changing: BoolArray | None = None,
) -> tuple[FloatArray, FloatArray, BoolArray]:
    """(N,) largest speed and acceleration over the drones, and where some drone moves
    relative to the leader (finite differences over ``t_s``, ``np.gradient``'s; the
    constant-step formula where the steps are equal to 1e-9 of the first).

    Only the stretches where a drone's offset from the leader changes (padded by a few
    samples) are differenced per drone; elsewhere every drone moves as the leader does,
    so its speed is the leader's and nothing moves relative to it
    (:func:`agri_formation.diff_kernels.kinematics_kernel`). ``changing`` (N - 1,), when given,
    marks where a drone's lateral coordinate or axis changes from one sample to the next (a
    superset of where its offset from the leader does), instead of finding that from the
    positions (where the rounding of ``(leader + o u) - leader`` also marks some clear lanes).
    """
    n = t_s.shape[0]
    speed, acc = np.empty(n), np.empty(n)
    moving = np.empty(n, dtype=np.bool_)
    given = changing is not None
    chg = np.ascontiguousarray(changing, dtype=np.bool_) if changing is not None else np.zeros(0, dtype=np.bool_)
    kinematics_kernel(np.ascontiguousarray(t_s, dtype=np.float64), np.ascontiguousarray(positions_m, dtype=np.float64),
                      np.ascontiguousarray(leader_xy_m, dtype=np.float64), speed, acc, moving, chg, given)
    return speed, acc, moving


def warp_factor(
    tau_s: FloatArray, positions_m: FloatArray, leader_xy_m: FloatArray, cfg: FormationConfig,
    changing: BoolArray | None = None,
) -> FloatArray:
    """(N,) clock stretch sigma >= 1 over the leader's time ``tau_s``.

    ``positions_m`` is (n, N, >=2), the drones' paths, and ``leader_xy_m`` (N, 2) the
    leader's, both sampled at ``tau_s``. Where no drone moves relative to the leader
    the leader's own time law (the planner's) stands (``changing``: :func:`kinematics`).
    """
    if tau_s.shape[0] < 3:
        return np.ones_like(tau_s)
    speed, acc, moving = kinematics(tau_s, positions_m, leader_xy_m, changing)
    return warp_factor_from(tau_s, speed=speed, acc=acc, moving=moving, cfg=cfg)


def warp_factor_from(
    tau_s: FloatArray, *, speed: FloatArray, acc: FloatArray, moving: BoolArray, cfg: FormationConfig,
) -> FloatArray:
    """:func:`warp_factor` from the samples' kinematics (:func:`kinematics`; >= 3 samples)."""
    # Where some drone moves relative to the leader (a detour, a lane turning in the path
    # frame) its whole acceleration is budgeted; elsewhere the leader's time law stands.
    acc_n = np.where(moving, acc / _ACCEL_SHARE, 0.0)
    need = np.maximum.reduce([
        np.ones_like(tau_s), speed / cfg.max_speed_mps, np.sqrt(acc_n / cfg.max_accel_mps2)
    ])
    excess = np.where(need > 1.0 + 1e-9, need - 1.0, 0.0)
    return 1.0 + envelope(excess, tau_s, cfg.warp_rate_per_s, cfg.warp_width_s)


def refine_warp(
    sigma: FloatArray, tau_s: FloatArray, tau_j: FloatArray, t_j: FloatArray, *, positions_m: FloatArray,
    leader_xy_m: FloatArray, cfg: FormationConfig, changing: BoolArray | None = None,
) -> tuple[FloatArray, bool]:
    """Stretch ``sigma`` (over ``tau_s``) where the retimed samples still break a limit.

    ``positions_m`` (n, M, >=2) and ``leader_xy_m`` (M, 2) are sampled at the new times
    ``t_j`` that came from leader times ``tau_j``. Where a drone moving relative to the
    leader exceeds the acceleration budget or the speed limit, the clock is slowed by
    the acceleration excess (a smooth bend's acceleration scales as 1 / sigma^2, a
    kink's between two samples only as 1 / sigma, so the full ratio) or by the speed
    excess (``changing``: :func:`kinematics`). Returns the new sigma and whether nothing needed it.
    """
    if t_j.shape[0] < 3:
        return sigma, True
    speed, acc, moving = kinematics(t_j, positions_m, leader_xy_m, changing)
    return refine_warp_from(sigma, tau_s, tau_j, speed=speed, acc=acc, moving=moving, cfg=cfg)


def refine_warp_from(
    sigma: FloatArray, tau_s: FloatArray, tau_j: FloatArray, *, speed: FloatArray, acc: FloatArray,
    moving: BoolArray, cfg: FormationConfig,
) -> tuple[FloatArray, bool]:
    """:func:`refine_warp` from the retimed samples' kinematics (:func:`kinematics`: ``speed``
    and ``acc`` are read only where ``moving``)."""
    # Back onto the leader's time (refine_excess_kernel): the largest excess of the new samples
    # near each tau (the two that bracket it and every one in the leader intervals on either
    # side: where the clock is slowed there are several new samples per leader sample, and a
    # kink's peak between two leader samples would otherwise need another round), with a 3 %
    # margin (2 % left the sim field's second round one sample at 1.0016); only where a limit
    # is exceeded (not a blanket stretch elsewhere), and only where some drone moves relative
    # to the leader.
    excess = np.empty(tau_s.shape[0])
    if not refine_excess_kernel(np.ascontiguousarray(sigma, dtype=np.float64), np.ascontiguousarray(tau_s),
                                np.ascontiguousarray(tau_j), speed, acc, moving, cfg.max_accel_mps2,
                                cfg.max_speed_mps, excess):
        return sigma, True
    return sigma + envelope(excess, tau_s, cfg.warp_rate_per_s, cfg.warp_width_s), False


def retime(leader: LeaderSamples, sigma: FloatArray, dt_s: float) -> tuple[LeaderSamples, FloatArray]:
    """Resample the leader at uniform ``dt_s`` of the stretched clock (ending on a sample).

    Returns the resampled leader (its ``t_s`` the new times from 0) and, per new
    sample, the leader time ``tau`` it came from.
    """
    _, grid, tau_j, xy, z, yaw, idx = retime_kernel(
        np.ascontiguousarray(leader.t_s, dtype=np.float64), np.ascontiguousarray(sigma, dtype=np.float64),
        float(dt_s), np.ascontiguousarray(leader.xy_m, dtype=np.float64),
        np.ascontiguousarray(leader.z_m, dtype=np.float64), np.ascontiguousarray(leader.yaw_rad, dtype=np.float64))
    out = LeaderSamples(t_s=grid, xy_m=xy, z_m=z, yaw_rad=yaw, spray=leader.spray[idx], phase=leader.phase[idx])
    return out, tau_j


def derivatives(t_s: FloatArray, positions_m: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Velocity and acceleration (n, N, 3) by second-order finite differences (``np.gradient``).

    Uniform sample times (every reference of the fan-out) take the constant-step
    formula, equal to the general one to rounding
    (:func:`agri_formation.diff_kernels.derivatives_kernel`).
    """
    if t_s.shape[0] < 3:
        z = np.zeros_like(positions_m)
        return z, z.copy()
    dt = np.diff(t_s)
    step = float(dt[0]) if np.ptp(dt) <= 1e-9 * float(dt[0]) else 0.0
    pos = np.ascontiguousarray(positions_m, dtype=np.float64)
    vel, acc = np.empty_like(pos), np.empty_like(pos)
    derivatives_kernel(np.ascontiguousarray(t_s, dtype=np.float64), pos, step, vel, acc)
    return vel, acc

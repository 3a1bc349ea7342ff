"""Fixtures of the agri_smc_controller tests: reference trajectories built from formulas."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from agri_common.trajectory import Trajectory
from agri_common.types import Phase


def _traj(t: np.ndarray, p: np.ndarray, v: np.ndarray, a: np.ndarray, yaw: np.ndarray, yaw_rate: np.ndarray,  # noqa: PLR0917
          phase: Phase | np.ndarray, spray: bool | np.ndarray = False) -> Trajectory:
    n = t.size
    ph = np.full(n, int(phase), dtype=np.uint8) if isinstance(phase, Phase) else phase
    sp = np.full(n, bool(spray)) if isinstance(spray, bool) else spray
    return Trajectory(t_s=t, position_m=p, velocity_mps=v, acceleration_mps2=a, yaw_rad=yaw,
                      yaw_rate_radps=yaw_rate, spray=sp, phase=ph, drone_id=0)


@pytest.fixture
def hover_traj() -> Callable[..., Trajectory]:
    """hover_traj(point, duration_s, phase=SPRAY, spray=False): hold one point."""

    def make(point: tuple[float, float, float], duration_s: float, phase: Phase = Phase.SPRAY,
             spray: bool = False) -> Trajectory:
        t = np.arange(0.0, duration_s + 1e-9, 0.1)
        n = t.size
        return _traj(t, np.tile(np.asarray(point, dtype=float), (n, 1)), np.zeros((n, 3)), np.zeros((n, 3)),
                     np.zeros(n), np.zeros(n), phase, spray)

    return make


@pytest.fixture
def circle_traj() -> Callable[..., Trajectory]:
    """circle_traj(radius_m, speed_mps, duration_s, z_m): counter-clockwise about the origin, path yaw."""

    def make(radius_m: float = 10.0, speed_mps: float = 4.0, duration_s: float = 30.0, z_m: float = 5.0) -> Trajectory:
        t = np.arange(0.0, duration_s, 0.02)
        w = speed_mps / radius_m
        c, s = np.cos(w * t), np.sin(w * t)
        z = np.zeros_like(t)
        p = np.stack([radius_m * c, radius_m * s, z + z_m], axis=1)
        v = np.stack([-speed_mps * s, speed_mps * c, z], axis=1)
        a = np.stack([-speed_mps * w * c, -speed_mps * w * s, z], axis=1)
        yaw = np.unwrap(np.arctan2(v[:, 1], v[:, 0]))
        return _traj(t, p, v, a, yaw, np.full(t.size, w), Phase.SPRAY)

    return make


@pytest.fixture
def line_traj() -> Callable[..., Trajectory]:
    """line_traj(speed_mps, duration_s, z_m, spray): along +x from rest at the origin, 2 m/s^2 to cruise."""

    def make(speed_mps: float = 4.0, duration_s: float = 20.0, z_m: float = 5.0, spray: bool = False) -> Trajectory:
        accel = 2.0
        t = np.arange(0.0, duration_s, 0.02)
        n = t.size
        t_ramp = speed_mps / accel
        x = np.where(t < t_ramp, 0.5 * accel * t**2, 0.5 * accel * t_ramp**2 + speed_mps * (t - t_ramp))
        vx = np.minimum(accel * t, speed_mps)
        ax = np.where(t < t_ramp, accel, 0.0)
        z = np.zeros(n)
        p = np.stack([x, z, np.full(n, z_m)], axis=1)
        return _traj(t, p, np.stack([vx, z, z], axis=1), np.stack([ax, z, z], axis=1), z, z, Phase.SPRAY, spray)

    return make


@pytest.fixture
def mission_traj() -> Callable[..., Trajectory]:
    """mission_traj(): take-off from the origin to 3 m, hover, descend to 0.3 m (LANDING), 1 m/s legs."""

    def make(hover_s: float = 2.0) -> Trajectory:
        dt = 0.05
        up = np.arange(0.0, 3.0, dt)
        hold = np.arange(0.0, hover_s, dt)
        down = np.arange(0.0, 2.7 + 1e-9, dt)
        z = np.concatenate([up, np.full(hold.size, 3.0), 3.0 - down])
        vz = np.concatenate([np.full(up.size, 1.0), np.zeros(hold.size), np.full(down.size, -1.0)])
        phase = np.concatenate([np.full(up.size, int(Phase.TAKEOFF)), np.full(hold.size, int(Phase.SPRAY)),
                                np.full(down.size, int(Phase.LANDING))]).astype(np.uint8)
        n = z.size
        t = np.arange(n) * dt
        p = np.stack([np.zeros(n), np.zeros(n), z], axis=1)
        v = np.stack([np.zeros(n), np.zeros(n), vz], axis=1)
        return _traj(t, p, v, np.zeros((n, 3)), np.zeros(n), np.zeros(n), phase)

    return make

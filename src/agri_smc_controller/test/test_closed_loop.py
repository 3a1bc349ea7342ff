"""Closed loop against the agri_sim core: convergence, circle, robustness, Lyapunov, landing."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from agri_common.trajectory import Trajectory
from agri_common.types import Controller
from agri_common.vehicle import VehicleParams
from agri_sim.disturbance import DisturbanceConfig
from agri_sim.fleet import FleetSim
from agri_smc_controller.closed_loop import ClosedLoopLog, run_closed_loop
from agri_smc_controller.config import PidConfig, SmcConfig, SmcGains
from agri_smc_controller.pid import PidController
from agri_smc_controller.runtime import ControllerRuntime
from agri_smc_controller.smc import SmcController

RATE_HZ = 100


def fly(traj: Trajectory, start_m: tuple[float, float, float], seconds: float, *, controller: Controller | None = None,
        disturbance: DisturbanceConfig | None = None, vehicle: VehicleParams | None = None,
        yaw_rad: float = 0.0) -> tuple[ClosedLoopLog, FleetSim]:
    veh = vehicle or VehicleParams()
    sim = FleetSim(veh, disturbance or DisturbanceConfig.calm(), 1, [start_m], initial_yaw_rad=[yaw_rad])
    rt = ControllerRuntime(0, controller or SmcController(SmcConfig(vehicle=veh)))
    rt.set_reference(traj)
    return run_closed_loop(sim, [rt], int(seconds * RATE_HZ)), sim


def after(log: ClosedLoopLog, t_s: float) -> np.ndarray:
    return log.error_m[log.t_s >= t_s, 0]


@pytest.mark.parametrize("offset", [(2.0, 0.0, 0.0), (-1.2, 1.6, 0.0), (0.0, 0.0, 2.0), (1.0, -1.0, -1.42)])
def test_converges_from_a_2_m_offset(hover_traj: Callable[..., Trajectory], offset: tuple[float, float, float]) -> None:
    target = np.array([0.0, 0.0, 5.0])
    log, _ = fly(hover_traj(tuple(target), 20.0), tuple(target + offset), 14.0)
    err = log.error_m[:, 0]
    assert err[0] == pytest.approx(np.linalg.norm(offset))
    assert err[0] >= 1.99
    assert after(log, 10.0).max() < 0.005
    assert err.max() <= err[0] + 0.05  # no overshoot beyond the start offset


def test_tracks_a_circle_in_wind_and_gusts(circle_traj: Callable[..., Trajectory]) -> None:
    traj = circle_traj(radius_m=10.0, speed_mps=4.0, duration_s=40.0)
    log, _ = fly(traj, (10.0, 0.0, 5.0), 35.0, disturbance=DisturbanceConfig(seed=3), yaw_rad=math.pi / 2)
    assert after(log, 8.0).max() < 0.05


def test_pid_baseline_tracks_the_same_circle(circle_traj: Callable[..., Trajectory]) -> None:
    traj = circle_traj(radius_m=10.0, speed_mps=4.0, duration_s=40.0)
    log, _ = fly(traj, (10.0, 0.0, 5.0), 35.0, controller=PidController(PidConfig()),
                 disturbance=DisturbanceConfig(seed=3), yaw_rad=math.pi / 2)
    tail = after(log, 8.0)
    assert tail.max() < 0.5
    smc_log, _ = fly(traj, (10.0, 0.0, 5.0), 35.0, disturbance=DisturbanceConfig(seed=3), yaw_rad=math.pi / 2)
    assert after(smc_log, 8.0).max() < tail.max()


def test_robust_to_a_40_percent_mass_drop(hover_traj: Callable[..., Trajectory]) -> None:
    # A 300 L/min valve empties the 16 L tank in 3.2 s: 40 kg -> 24 kg, a 40 % drop, while hovering.
    veh = VehicleParams(spray_flow_l_per_min=300.0)
    log, sim = fly(hover_traj((0.0, 0.0, 5.0), 20.0, spray=True), (0.0, 0.0, 5.0), 8.0, vehicle=veh)
    mass = log.mass_kg[:, 0]
    assert mass[0] == pytest.approx(40.0)
    assert mass[-1] == pytest.approx(24.0)
    assert log.error_m[:, 0].max() < 0.02
    assert sim.tank_l()[0] == 0.0


def test_robust_to_5_mps_gusts(line_traj: Callable[..., Trajectory]) -> None:
    gusts = DisturbanceConfig(wind_speed_mps=0.0, gust_peak_mps=5.0, gust_min_fraction=1.0,
                              gust_duration_s=(1.0, 2.0), gust_gap_s=(1.0, 2.0), wind_direction_rad=math.pi / 2,
                              dv_max_mps2=0.0, domega_max_radps2=0.0, seed=1)
    log, _ = fly(line_traj(speed_mps=4.0, duration_s=20.0), (0.0, 0.0, 5.0), 18.0, disturbance=gusts)
    assert after(log, 2.0).max() < 0.05


def test_robust_to_a_reference_step(hover_traj: Callable[..., Trajectory]) -> None:
    t = np.arange(0.0, 12.0, 0.05)
    n = t.size
    p = np.tile([0.0, 0.0, 5.0], (n, 1))
    p[t >= 3.0, 0] += 1.0
    base = hover_traj((0.0, 0.0, 5.0), 12.0)
    step = Trajectory(t, p, np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n), np.zeros(n), np.zeros(n, bool),
                      np.full(n, int(base.phase[0]), np.uint8))
    log, _ = fly(step, (0.0, 0.0, 5.0), 12.0)  # 1 m at 0.3 m/s approach: about 5 s
    err = log.error_m[:, 0]
    jump = log.t_s >= 3.0
    assert err[jump][0] == pytest.approx(1.0, abs=1e-3)
    assert err[jump].max() <= err[jump][0] + 1e-6  # it never moves away from the new point
    assert after(log, 10.0).max() < 0.005
    x = log.position_m[:, 0, 0]
    assert x.max() < 1.0 + 0.02  # overshoot below 2 cm


def test_lyapunov_function_decreases_along_a_nominal_run(hover_traj: Callable[..., Trajectory]) -> None:
    # The paper's law as printed (no approach saturation), small start error, no disturbance.
    # Step by step V1 can tick up while the attitude loop still lags (the cascade is not the
    # ideal thrust-vector model of the proof), so the property is on 0.2 s blocks: the largest
    # V of each block is below that of the block before, until V reaches numerical zero.
    ctrl = SmcController(SmcConfig(gains=SmcGains(approach_speed_mps=1e6)))
    log, _ = fly(hover_traj((0.0, 0.0, 5.0), 10.0), (0.02, -0.01, 5.01), 3.0, controller=ctrl)
    block = 20
    for j, floor in ((0, 1e-12), (1, 1e-10)):
        v = log.lyapunov[:, 0, j]
        assert v[0] > 1e-3
        peaks = v[: v.size // block * block].reshape(-1, block).max(axis=1)
        live = peaks[:-1] > floor
        assert np.all(peaks[1:][live] < peaks[:-1][live])
        assert v[-1] < 1e-6 * v[0]


def test_takes_off_flies_and_lands(mission_traj: Callable[..., Trajectory]) -> None:
    traj = mission_traj()
    log, sim = fly(traj, (0.0, 0.0, 0.0), traj.duration_s + 3.0)
    assert log.landed[0, 0]
    assert log.landed[-1, 0]
    assert log.position_m[:, 0, 2].max() == pytest.approx(3.0, abs=0.05)
    assert log.thrust_n[-1, 0] == 0.0
    assert sim.contact_speed_mps()[0] == 0.0  # touched down slower than the touchdown speed

"""Inner loops of the simulated autopilot, closed around the sim core (agri_sim.fleet.FleetSim)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_common.vehicle import VehicleParams
from agri_sim.disturbance import DisturbanceConfig
from agri_sim.fleet import FleetSim
from agri_sim.mavlink_vehicle_control import CopterInnerLoops, GuidedTarget, TargetKind

VEHICLE = VehicleParams()


def _fly(target: GuidedTarget, steps: int, start: tuple[float, float, float] = (0.0, 0.0, 5.0),
         disturbance: DisturbanceConfig | None = None) -> list[np.ndarray]:
    sim = FleetSim(VEHICLE, disturbance or DisturbanceConfig.calm(), 1, [list(start)])
    loops = CopterInnerLoops(VEHICLE)
    out = []
    for k in range(steps):
        s = sim.states()[0]
        out.append(np.concatenate([s.position_m, s.velocity_mps, s.attitude_rad]))
        sim.step([loops.update(k * 0.01, s, target)])
    return out


def test_position_target_20m_away_is_reached_without_exceeding_the_speed_limit() -> None:
    trace = np.array(_fly(GuidedTarget(TargetKind.POSITION, position_m=np.array([20.0, 0.0, 5.0])), 1000))
    assert np.linalg.norm(trace[-1, 0:3] - [20.0, 0.0, 5.0]) < 0.3
    assert np.max(np.linalg.norm(trace[:, 3:5], axis=1)) <= 5.0 + 0.5  # WPNAV_SPEED 5 m/s (recording: 5.39)
    assert np.max(np.abs(trace[:, 2] - 5.0)) < 0.3
    assert np.max(np.abs(trace[:, 6:8])) <= math.radians(30.0) + 0.02  # ANGLE_MAX


def test_velocity_target_is_held() -> None:
    trace = np.array(_fly(GuidedTarget(TargetKind.VELOCITY, velocity_mps=np.array([0.0, 2.0, 0.0])), 500))
    assert trace[-1, 4] == pytest.approx(2.0, abs=0.05)
    assert abs(trace[-1, 5]) < 0.05


def test_attitude_target_with_zero_climb_keeps_altitude() -> None:
    target = GuidedTarget(TargetKind.ATTITUDE, attitude_rad=np.array([0.0, math.radians(5.0), 0.0]), climb_rate_mps=0.0)
    trace = np.array(_fly(target, 300))
    assert math.degrees(trace[-1, 7]) == pytest.approx(5.0, abs=0.2)
    assert abs(trace[-1, 2] - 5.0) < 0.1
    assert trace[-1, 3] > 0.5  # pitched nose-down about +y (FLU): accelerates east


def test_idle_commands_nothing() -> None:
    loops = CopterInnerLoops(VEHICLE)
    s = FleetSim(VEHICLE, DisturbanceConfig.calm(), 1, [[0.0, 0.0, 0.0]]).states()[0]
    cmd = loops.update(0.0, s, GuidedTarget(TargetKind.IDLE))
    assert cmd.collective_thrust_n == 0.0
    assert not np.any(cmd.moment_body_nm)


@given(st.floats(-30.0, 30.0), st.floats(-30.0, 30.0), st.floats(-3.0, 3.0))
@settings(max_examples=25, deadline=None)
def test_commands_respect_the_vehicle_limits(dx: float, dy: float, yaw: float) -> None:
    sim = FleetSim(VEHICLE, DisturbanceConfig.calm(), 1, [[0.0, 0.0, 5.0]])
    loops = CopterInnerLoops(VEHICLE)
    target = GuidedTarget(TargetKind.POSITION, position_m=np.array([dx, dy, 8.0]), yaw_rad=yaw)
    for k in range(50):
        s = sim.states()[0]
        cmd = loops.update(k * 0.01, s, target)
        assert VEHICLE.min_thrust_n <= cmd.collective_thrust_n <= VEHICLE.max_thrust_n
        assert np.all(np.abs(cmd.moment_body_nm) <= np.asarray(VEHICLE.max_moment_nm) + 1e-9)
        sim.step([cmd])

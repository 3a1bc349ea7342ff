"""Holds, the offline lockstep runner, the hover-and-track law and the stand-in mission."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_common.trajectory import Trajectory
from agri_common.types import ControlCommand, DroneStateCore, Phase, ReferencePoint
from agri_common.vehicle import VehicleParams
from agri_sim.disturbance import DisturbanceConfig
from agri_sim.errors import SimConfigError
from agri_sim.fleet import FleetSim
from agri_sim.mission import MissionSpec, default_homes_m, lane_offsets_m, mission_trajectories
from agri_sim.runner import HoverTrackController, run_lockstep


def _cmd(thrust: float, spray: bool = False, hold: bool = False) -> ControlCommand:
    return ControlCommand(thrust_world_n=np.zeros(3), collective_thrust_n=thrust, moment_body_nm=np.zeros(3),
                          attitude_setpoint_rad=np.zeros(3), spray=spray, hold=hold)


def test_hold_hovers_in_place_with_spray_off_in_wind() -> None:
    vp = VehicleParams()
    sim = FleetSim(vp, DisturbanceConfig(seed=4), 3, [[0, 0, 5.0], [10, 0, 5.0], [20, 0, 0.0]])
    start = sim.state_array()
    for _ in range(1500):  # 15 s: drone 0 no command, drone 1 hold=True, drone 2 landed and holding
        sim.step([None, _cmd(0.0, spray=True, hold=True), None])
        assert sim.holding.all()
        assert not sim.spraying().any()
    x = sim.state_array()
    assert np.linalg.norm(x[:2, 0:3] - start[:2, 0:3], axis=1).max() < 0.5
    assert sim.tank_l()[1] == vp.initial_tank_l
    assert sim.landed[2]
    np.testing.assert_array_equal(x[2, 0:3], start[2, 0:3])
    assert [s.holding for s in sim.states()] == [True, True, True]


def test_hold_ends_when_commands_resume_and_a_new_hold_captures_a_new_target() -> None:
    vp = VehicleParams()
    sim = FleetSim(vp, DisturbanceConfig.calm(), 1, [[0, 0, 5.0]])
    for _ in range(50):
        sim.step([None])
    climb = _cmd(vp.hover_thrust_n(16.0) * 1.2)
    for _ in range(100):
        sim.step([climb])
    assert not sim.holding[0]
    z_resume = sim.state_array()[0, 2]
    assert z_resume > 5.5
    for _ in range(600):
        sim.step([None], hold=None)
    assert sim.state_array()[0, 2] == pytest.approx(z_resume, abs=0.5)


def test_hold_mask_forces_a_hold() -> None:
    vp = VehicleParams()
    sim = FleetSim(vp, DisturbanceConfig.calm(), 2, [[0, 0, 5.0], [10, 0, 5.0]])
    sim.step([_cmd(600.0), _cmd(600.0)], hold=[False, True])
    assert sim.holding.tolist() == [False, True]
    assert sim.state_array()[0, 5] > sim.state_array()[1, 5]


class _Recorder:
    """A controller that records what the runner gives it and commands hover."""

    def __init__(self, thrust: float) -> None:
        self.calls: list[tuple[float, float, float]] = []
        self.thrust = thrust

    def update(self, t_s: float, state: DroneStateCore, reference: ReferencePoint) -> ControlCommand:
        self.calls.append((t_s, float(state.position_m[2]), float(reference.position_m[0])))
        return _cmd(self.thrust)

    def reset(self) -> None:
        self.calls.clear()


def _ramp(t_end: float = 10.0) -> Trajectory:
    t = np.linspace(0.0, t_end, 11)
    pos = np.zeros((11, 3))
    pos[:, 0] = t
    return Trajectory(t_s=t, position_m=pos, velocity_mps=np.zeros((11, 3)), acceleration_mps2=np.zeros((11, 3)),
                      yaw_rad=np.zeros(11), yaw_rate_radps=np.zeros(11), spray=np.zeros(11, dtype=bool),
                      phase=np.full(11, int(Phase.SPRAY), dtype=np.uint8))


def test_runner_calls_update_with_state_k_at_t_k_and_reference_from_the_first_answer() -> None:
    vp = VehicleParams()
    sim = FleetSim(vp, DisturbanceConfig.calm(), 1, [[0, 0, 5.0]])
    for _ in range(7):
        sim.step([_cmd(vp.hover_thrust_n(16.0) * 1.1)])
    rec = _Recorder(vp.hover_thrust_n(16.0))
    log = run_lockstep(sim, [rec], [_ramp()], 20)
    assert log.first_step == 7
    assert log.t_s.shape == (21,)
    assert sim.step_index == 27
    np.testing.assert_allclose(log.t_s, (7 + np.arange(21)) / 100.0)
    for j, (t, z, ref_x) in enumerate(rec.calls):
        assert t == log.t_s[j]
        assert z == log.x[j, 0, 2]  # the state the controller saw is state k of the log
        assert ref_x == pytest.approx(t - log.t_s[0])
    assert len(rec.calls) == 20
    with pytest.raises(SimConfigError):
        run_lockstep(sim, [rec, rec], [_ramp()], 3)


def test_offline_runs_are_bit_identical_for_a_seed() -> None:
    vp = VehicleParams()
    trajs = mission_trajectories(3)

    def run(seed: int) -> np.ndarray:
        sim = FleetSim(vp, DisturbanceConfig(seed=seed), 3, default_homes_m(3))
        return run_lockstep(sim, [HoverTrackController(vp) for _ in range(3)], trajs, 400).x

    a, b, c = run(1), run(1), run(2)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_hover_track_takes_off_follows_the_mission_and_lands_home() -> None:
    vp = VehicleParams()
    spec = MissionSpec(field_length_m=60.0, pass_y_m=(15.0,))
    trajs = mission_trajectories(2, spec)
    sim = FleetSim(vp, DisturbanceConfig(seed=3), 2, default_homes_m(2, spec))
    steps = round((max(t.duration_s for t in trajs) + 8.0) * 100)
    log = run_lockstep(sim, [HoverTrackController(vp) for _ in range(2)], trajs, steps)
    for i, tr in enumerate(trajs):
        samples = [tr.sample(t) for t in log.t_s]
        ref = np.array([r.position_m for r in samples])
        on_pass = np.array([r.phase == Phase.SPRAY for r in samples])
        settled = on_pass & (np.cumsum(on_pass) > 900)  # 9 s into the pass: the slow PD law has settled
        assert settled.sum() > 300
        err = np.linalg.norm(log.position_m[:, i] - ref, axis=1)
        assert err[settled].max() < 0.1
    assert np.all(log.landed[-1])
    np.testing.assert_allclose(log.position_m[-1, :, :2], default_homes_m(2, spec)[:, :2], atol=0.5)
    used = vp.initial_tank_l - sim.tank_l()
    np.testing.assert_allclose(used, 60.0 / 4.0 * vp.spray_flow_l_per_min / 60.0, rtol=0.02)


def test_mission_layout() -> None:
    np.testing.assert_array_equal(lane_offsets_m(5, 6.0), [-12, -6, 0, 6, 12])
    homes = default_homes_m(5)
    np.testing.assert_array_equal(homes[:, 1], -10.0)
    np.testing.assert_array_equal(homes[:, 2], 0.0)
    trajs = mission_trajectories(5)
    spray_time = [float(np.sum(np.diff(t.t_s)[t.spray[:-1]])) for t in trajs]
    np.testing.assert_allclose(spray_time, 3 * 150.0 / 4.0, rtol=1e-9)
    with pytest.raises(SimConfigError):
        MissionSpec(cruise_mps=0.0)


@settings(max_examples=12, deadline=None)
@given(v=st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3), att=st.lists(st.floats(-0.3, 0.3), min_size=3,
       max_size=3), rates=st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3))
def test_hold_law_returns_to_where_the_hold_began(v: list[float], att: list[float], rates: list[float]) -> None:
    sim = FleetSim(VehicleParams(), DisturbanceConfig.calm(), 1, [[0.0, 0.0, 20.0]])
    sim._x[0, 3:6] = v
    sim._x[0, 6:9] = att
    sim._x[0, 9:12] = rates
    for _ in range(2000):  # 20 s of hold
        sim.step([None])
    s = sim.states()[0]
    np.testing.assert_allclose(s.position_m, [0.0, 0.0, 20.0], atol=0.05)
    np.testing.assert_allclose(s.velocity_mps, 0.0, atol=0.02)
    assert s.attitude_rad[2] == pytest.approx(att[2], abs=0.01)  # the yaw it had

"""ControllerRuntime: the lockstep protocol, references, end of trajectory, landing, stale states."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from agri_common.fleet_clock import DEFAULT_RAMP_S, FleetClock, rewind_duration_s
from agri_common.trajectory import Trajectory
from agri_common.types import ControlCommand, DroneStateCore, Phase, ReferencePoint
from agri_smc_controller.runtime import ControllerRuntime, RuntimeConfig
from agri_smc_controller.smc import SmcController


class Recorder:
    """A controller that records what it is asked and answers a distinct command per call."""

    def __init__(self) -> None:
        self.calls: list[tuple[float, ReferencePoint]] = []

    def update(self, t_s: float, state: DroneStateCore, reference: ReferencePoint) -> ControlCommand:
        self.calls.append((t_s, reference))
        n = float(len(self.calls))
        return ControlCommand(np.array([0.0, 0.0, n]), n, np.zeros(3), np.zeros(3), spray=reference.spray)

    def reset(self) -> None:
        self.calls.clear()


def state(z: float = 5.0, landed: bool = False, holding: bool = False) -> DroneStateCore:
    return DroneStateCore(np.array([1.0, 2.0, z]), np.zeros(3), np.array([0.0, 0.0, 0.3]), np.zeros(3), 40.0,
                          tank_l=16.0, landed=landed, holding=holding)


def test_no_answer_before_a_reference(hover_traj: Callable[..., Trajectory]) -> None:
    rt = ControllerRuntime(0, Recorder())
    assert rt.on_state(0, 0.0, state()) is None
    assert rt.on_state(1, 0.01, state()) is None
    rt.set_reference(hover_traj((0.0, 0.0, 5.0), 10.0))
    assert rt.on_state(1, 0.01, state()) is not None


def test_one_command_per_step_resent_unchanged(hover_traj: Callable[..., Trajectory]) -> None:
    ctrl = Recorder()
    rt = ControllerRuntime(0, ctrl)
    rt.set_reference(hover_traj((0.0, 0.0, 5.0), 10.0))
    first = rt.on_state(0, 0.0, state())
    again = rt.on_state(0, 0.0, state(z=7.0))
    assert again is first
    assert len(ctrl.calls) == 1
    second = rt.on_state(1, 0.01, state())
    assert second is not None
    assert second is not first
    assert len(ctrl.calls) == 2
    assert rt.on_state(0, 0.0, state()) is None  # an older step gets no answer
    assert rt.last_step == 1


def test_zero_stamp_starts_at_the_first_answered_state(line_traj: Callable[..., Trajectory]) -> None:
    ctrl = Recorder()
    rt = ControllerRuntime(0, ctrl)
    traj = line_traj(speed_mps=4.0)
    rt.set_reference(traj, stamp_s=0.0)
    rt.on_state(500, 5.0, state())
    rt.on_state(600, 6.0, state())
    assert rt.start_time_s == 5.0
    assert np.allclose(ctrl.calls[0][1].position_m, traj.sample(0.0).position_m)
    assert np.allclose(ctrl.calls[1][1].position_m, traj.sample(1.0).position_m)


def test_nonzero_stamp_is_the_absolute_start(line_traj: Callable[..., Trajectory]) -> None:
    ctrl = Recorder()
    rt = ControllerRuntime(0, ctrl)
    traj = line_traj()
    rt.set_reference(traj, stamp_s=2.0)
    rt.on_state(500, 5.0, state())
    assert np.allclose(ctrl.calls[0][1].position_m, traj.sample(3.0).position_m)


def test_start_from_vehicle_waits_for_the_vehicle_clock(line_traj: Callable[..., Trajectory]) -> None:
    ctrl = Recorder()
    rt = ControllerRuntime(0, ctrl, RuntimeConfig(lockstep=False, start_from_vehicle=True))
    traj = line_traj(speed_mps=4.0, spray=True)
    rt.set_reference(traj, stamp_s=1.0)  # the stamp does not start it: the vehicle does
    ground = rt.compute(2.0, state(z=0.0, landed=True))
    assert ground.collective_thrust_n == 0.0
    assert not ground.spray
    assert rt.status().phase is Phase.IDLE
    assert rt.status().progress_pct == 0.0
    assert rt.start_time_s is None
    climbing = rt.compute(3.0, state(z=2.0))  # the autopilot's own take-off: hold where it is, spray off
    assert not climbing.spray
    assert rt.status().phase is Phase.TAKEOFF
    assert "waiting" in rt.status().detail
    assert np.allclose(ctrl.calls[-1][1].position_m, [1.0, 2.0, 2.0])
    rt.set_start(4.5)
    cmd = rt.compute(6.0, state())
    assert rt.start_time_s == 4.5
    assert np.allclose(ctrl.calls[-1][1].position_m, traj.sample(1.5).position_m)
    assert cmd.spray
    assert rt.status().progress_pct == pytest.approx(100.0 * 1.5 / traj.duration_s)
    rt.set_reference(line_traj(speed_mps=2.0))  # a new plan keeps the vehicle's clock until a new start comes
    assert rt.start_time_s == 4.5
    plain = ControllerRuntime(0, Recorder())
    plain.set_reference(traj)
    plain.set_start(100.0)  # without start_from_vehicle the vehicle's clock is ignored
    plain.compute(2.0, state())
    assert plain.start_time_s == 2.0


def test_a_fleet_hold_stops_the_reference_along_its_path_and_resumes_it(
    line_traj: Callable[..., Trajectory],
) -> None:
    ctrl = Recorder()
    rt = ControllerRuntime(0, ctrl, RuntimeConfig(lockstep=False, start_from_vehicle=True))
    traj = line_traj(speed_mps=4.0, spray=True)
    rt.set_reference(traj)
    rt.set_start(100.0)
    rt.set_fleet_clock(FleetClock((105.0,), (True,), reason="drone 2: link lost"))
    rt.compute(104.0, state())
    assert np.allclose(ctrl.calls[-1][1].position_m, traj.sample(4.0).position_m)
    assert rt.status().detail == ""
    half = rt.compute(105.0 + DEFAULT_RAMP_S / 2, state())  # slowing down on the path: half speed
    ref = ctrl.calls[-1][1]
    assert np.allclose(ref.velocity_mps, [2.0, 0.0, 0.0])  # half the 4 m/s cruise
    assert half.spray
    assert rt.status().detail == "fleet hold: drone 2: link lost"
    assert rt.status().phase is Phase.SPRAY  # its own vehicle is not in a failsafe hold
    stopped = rt.compute(120.0, state())
    ref = ctrl.calls[-1][1]
    frozen = traj.sample(5.0 + DEFAULT_RAMP_S / 2).position_m
    assert np.allclose(ref.position_m, frozen)
    assert np.allclose(ref.velocity_mps, 0.0)
    assert not stopped.spray  # no dosing of one spot
    progress = rt.status().progress_pct
    rt.compute(125.0, state())
    assert rt.status().progress_pct == progress
    rt.set_fleet_clock(FleetClock((105.0, 130.0), (True, False)))
    rt.compute(130.0 + DEFAULT_RAMP_S, state())  # back at full speed, 25 s behind the plan
    assert np.allclose(ctrl.calls[-1][1].position_m, traj.sample(130.0 + DEFAULT_RAMP_S - 100.0 - 25.0).position_m)
    assert rt.status().detail == ""


def test_after_a_fleet_rewind_the_valve_stays_shut_over_what_the_drone_sprayed(
    line_traj: Callable[..., Trajectory],
) -> None:
    rt = ControllerRuntime(0, Recorder(), RuntimeConfig(lockstep=False, start_from_vehicle=True))
    traj = line_traj(speed_mps=4.0, spray=True)
    rt.set_reference(traj)
    rt.set_start(0.0)
    sprayed = state()
    sprayed = DroneStateCore(sprayed.position_m, sprayed.velocity_mps, sprayed.attitude_rad, sprayed.body_rate_radps,
                             sprayed.mass_kg, tank_l=16.0, spraying=True)
    for k in range(1, 51):  # sprayed up to reference time 5 s
        assert rt.compute(0.1 * k, sprayed).spray
    d = rewind_duration_s(2.0, DEFAULT_RAMP_S)
    rt.set_fleet_clock(FleetClock((5.0, 20.0, 30.0), (True, True, False), rewinds_s=(0.0, 2.0, 0.0)))
    tau_back = 5.0 + DEFAULT_RAMP_S / 2 - 2.0  # stopped at 6.5 s of reference, rewound to 4.5 s
    assert not rt.compute(20.0 + d / 2, state()).spray  # running back
    assert 30.0 + d < 40.0
    t = 30.0 + DEFAULT_RAMP_S  # going on again at full speed from 4.5 s + 1.5 s = 6.0 s of reference...
    tau = tau_back + DEFAULT_RAMP_S / 2
    assert tau > 5.0
    assert rt.compute(t, state()).spray  # ... beyond what it sprayed (5 s): the valve opens
    rt2 = ControllerRuntime(0, Recorder(), RuntimeConfig(lockstep=False, start_from_vehicle=True))
    rt2.set_reference(traj)
    rt2.set_start(0.0)
    for k in range(1, 51):
        rt2.compute(0.1 * k, sprayed)
    rt2.set_fleet_clock(FleetClock((5.0, 20.0, 30.0), (True, True, False), rewinds_s=(0.0, 2.0, 0.0)))
    assert not rt2.compute(30.0 + 1.0, state()).spray  # reference ~4.7 s: sprayed already


def test_without_reference_stays_on_the_ground_or_holds_in_place() -> None:
    ctrl = Recorder()
    rt = ControllerRuntime(0, ctrl, RuntimeConfig(require_reference=False))
    cmd = rt.on_state(0, 0.0, state(z=0.0, landed=True))
    assert cmd is not None
    assert cmd.collective_thrust_n == 0.0
    assert not cmd.spray
    assert np.allclose(cmd.moment_body_nm, 0.0)
    assert not ctrl.calls
    assert rt.status().phase is Phase.IDLE
    cmd = rt.on_state(1, 0.01, state(z=4.0))
    assert cmd is not None
    assert ctrl.calls
    target = ctrl.calls[-1][1]
    assert np.allclose(target.position_m, [1.0, 2.0, 4.0])
    assert not target.spray
    assert rt.status().phase is Phase.HOLD


def test_end_of_trajectory_holds_the_last_point(line_traj: Callable[..., Trajectory]) -> None:
    ctrl = Recorder()
    rt = ControllerRuntime(0, ctrl)
    traj = line_traj(duration_s=2.0, spray=True)
    rt.set_reference(traj)
    rt.on_state(0, 0.0, state())
    cmd = rt.on_state(1, 10.0, state())
    ref = ctrl.calls[-1][1]
    assert np.allclose(ref.position_m, traj.position_m[-1])
    assert np.allclose(ref.velocity_mps, 0.0)
    assert cmd is not None
    assert not cmd.spray
    assert rt.status().progress_pct == 100.0


def test_landing_phase_descends_then_idles(mission_traj: Callable[..., Trajectory]) -> None:
    ctrl = Recorder()
    rt = ControllerRuntime(0, ctrl, RuntimeConfig(landing_speed_mps=0.4))
    traj = mission_traj()
    rt.set_reference(traj)
    rt.on_state(0, 0.0, state(z=0.0, landed=True))
    end = traj.duration_s
    rt.on_state(1, end + 1.0, state(z=0.3))
    ref = ctrl.calls[-1][1]
    assert ref.phase is Phase.LANDING
    assert np.isclose(ref.velocity_mps[2], -0.4)
    assert np.isclose(ref.position_m[2], 0.3)
    assert rt.status().phase is Phase.LANDING
    cmd = rt.on_state(2, end + 2.0, state(z=0.0, landed=True))
    assert cmd is not None
    assert cmd.collective_thrust_n == 0.0
    assert rt.status().phase is Phase.LANDED


def test_status_follows_the_reference_phase(mission_traj: Callable[..., Trajectory]) -> None:
    rt = ControllerRuntime(0, Recorder())
    traj = mission_traj()
    rt.set_reference(traj)
    rt.on_state(0, 0.0, state(z=0.0, landed=True))
    assert rt.status().phase is Phase.TAKEOFF
    rt.on_state(1, 3.5, state(z=3.0))
    assert rt.status().phase is Phase.SPRAY
    assert rt.status().progress_pct == pytest.approx(100.0 * 3.5 / traj.duration_s)
    rt.on_state(2, 3.6, state(z=3.0, holding=True))
    assert rt.status().phase is Phase.HOLD


def test_stale_state_commands_a_hold(hover_traj: Callable[..., Trajectory]) -> None:
    rt = ControllerRuntime(0, SmcController(), RuntimeConfig(lockstep=False, state_timeout_s=0.5))
    rt.set_reference(hover_traj((1.0, 2.0, 5.0), 10.0))
    assert rt.tick(0.0) is None  # no state yet
    rt.store_state(0.0, state(), received_s=100.0)
    fresh = rt.tick(100.2)
    assert fresh is not None
    assert not fresh.hold
    assert not rt.stale
    assert rt.tick(100.3) is fresh  # same state: same command
    held = rt.tick(100.6)
    assert held is not None
    assert held.hold
    assert not held.spray
    assert rt.stale
    assert rt.status().phase is Phase.HOLD
    rt.store_state(0.7, state(), received_s=100.7)
    again = rt.tick(100.7)
    assert again is not None
    assert not again.hold
    assert not rt.stale


def test_runtime_config_validation() -> None:
    with pytest.raises(ValueError, match="state_timeout_s"):
        RuntimeConfig(state_timeout_s=0.0)

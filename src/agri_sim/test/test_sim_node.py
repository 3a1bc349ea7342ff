"""sim_node as a separate process, driven by a scripted controller in the test.

Lockstep: the step count matches the commands sent, a missing command stalls the
step, a silent drone is declared lost and holds, and the ROS run reproduces the
offline core run. Real-time: a silent drone holds. Bad input: refused and counted,
the node keeps running; a non-physical parameter stops the node with exit 2.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy

from agri_common.launch import NodeProcess, node_argv, ros_param_args
from agri_common.msg_convert import command_to_msg, state_from_msg
from agri_common.types import ControlCommand
from agri_common.vehicle import VehicleParams
from agri_msgs.msg import DroneCommand, DroneState, FleetCommand, FleetState
from agri_sim.disturbance import DisturbanceConfig
from agri_sim.fleet import FleetSim
from agri_sim.mission import default_homes_m, mission_trajectories
from agri_sim.runner import HoverTrackController, run_lockstep

pytestmark = pytest.mark.graph
QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
VP = VehicleParams()


def _hover_cmd(thrust: float = VP.hover_thrust_n(VP.initial_tank_l), hold: bool = False) -> ControlCommand:
    return ControlCommand(thrust_world_n=np.array([0.0, 0.0, thrust]), collective_thrust_n=thrust,
                          moment_body_nm=np.zeros(3), attitude_setpoint_rad=np.zeros(3), hold=hold)


class Driver:
    """A scripted controller: answers each state k with ``policy(k, states)``.

    ``policy`` returns {drone_id: ControlCommand} to send for step k, or None to stay
    silent; drones in ``per_drone`` go on /drone_<i>/command, the rest in one
    /fleet/command. Answers are cached per step and re-sent unchanged.
    """

    def __init__(self, n: int, policy: Callable[[int, list[Any]], dict[int, ControlCommand] | None],
                 per_drone: frozenset[int] = frozenset()) -> None:
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node("scripted_controller", context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.n = n
        self.policy = policy
        self.per_drone = per_drone
        self.fleet_states: dict[int, Any] = {}
        self.state_counts: dict[int, int] = {}
        self.drone_states: dict[int, list[Any]] = {i: [] for i in range(n)}
        self.answers: dict[int, dict[int, ControlCommand] | None] = {}
        self.fleet_pub = self.node.create_publisher(FleetCommand, "/fleet/command", QOS)
        self.drone_pubs = [self.node.create_publisher(DroneCommand, f"/drone_{i}/command", QOS) for i in range(n)]
        self.node.create_subscription(FleetState, "/fleet/state", self._on_fleet, QOS)
        for i in range(n):
            self.node.create_subscription(DroneState, f"/drone_{i}/state",
                                          lambda m, i=i: self.drone_states[i].append(m), QOS)

    def _on_fleet(self, msg: FleetState) -> None:
        k = int(msg.step)
        self.fleet_states[k] = msg
        self.state_counts[k] = self.state_counts.get(k, 0) + 1
        if k not in self.answers:
            self.answers[k] = self.policy(k, list(msg.drones))
        answer = self.answers[k]
        if not answer:
            return
        fleet = FleetCommand(step=k)
        for i, cmd in answer.items():
            m = command_to_msg(cmd, i, k)
            if i in self.per_drone:
                self.drone_pubs[i].publish(m)
            else:
                fleet.commands.append(m)
        if fleet.commands:
            self.fleet_pub.publish(fleet)

    @property
    def last_step(self) -> int:
        return max(self.fleet_states, default=-1)

    def spin_until(self, pred: Callable[[], bool], timeout_s: float) -> bool:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)
            if pred():
                return True
        return pred()

    def spin_for(self, duration_s: float) -> None:
        self.spin_until(lambda: False, duration_s)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)


def _sim(tmp_path: Path, name: str, **params: object) -> NodeProcess:
    argv = node_argv("agri_sim", "sim_node", ros_args=ros_param_args(params))
    return NodeProcess(argv, tmp_path / f"{name}.log")


@pytest.fixture
def drivers() -> Iterator[list[Driver]]:
    made: list[Driver] = []
    yield made
    for d in made:
        d.close()


def test_lockstep_step_count_matches_and_a_missing_command_stalls(tmp_path: Path, drivers: list[Driver]) -> None:
    n_steps = 60
    driver = Driver(3, lambda k, _s: {i: _hover_cmd() for i in range(3)} if k < n_steps else None,
                    per_drone=frozenset({0}))
    drivers.append(driver)
    with _sim(tmp_path, "sim", n_drones=3, lockstep_drone_timeout_s=0.0, resend_period_s=0.1) as proc:
        assert driver.spin_until(lambda: driver.last_step >= n_steps, 30.0), proc.output()
        driver.spin_for(1.0)  # no command for step n_steps: the sim must wait
        assert driver.last_step == n_steps
        assert driver.state_counts[n_steps] >= 5  # state k republished while waiting
        assert all(driver.state_counts[k] >= 1 for k in range(n_steps + 1))
        last = driver.fleet_states[n_steps]
        assert last.header.stamp.sec == 0
        assert last.header.stamp.nanosec == n_steps * 10_000_000
        assert [d.step for d in last.drones] == [n_steps] * 3
        assert all(driver.drone_states[i][-1].step == n_steps for i in range(3))
        states = [state_from_msg(d) for d in last.drones]
        # thrust = weight does not lift a landed drone
        np.testing.assert_allclose([s.position_m for s in states], default_homes_m(3), atol=1e-9)
        assert proc.poll() is None
    assert "Traceback" not in proc.output()  # SIGINT is a clean stop (the exit code depends on the load: not checked)


def test_lockstep_silent_drone_is_lost_holds_and_the_rest_go_on(tmp_path: Path, drivers: list[Driver]) -> None:
    def policy(k: int, _s: list[Any]) -> dict[int, ControlCommand]:
        climb = _hover_cmd(1.3 * VP.hover_thrust_n(16.0)) if k < 100 else _hover_cmd()
        return {i: climb for i in range(3) if i != 2 or k < 20}

    driver = Driver(3, policy)
    drivers.append(driver)
    with _sim(tmp_path, "sim", n_drones=3, lockstep_drone_timeout_s=0.3) as proc:
        assert driver.spin_until(lambda: driver.last_step >= 120, 40.0), proc.output()
        last = driver.fleet_states[driver.last_step]
        assert [bool(d.holding) for d in last.drones] == [False, False, True]
        assert last.drones[2].mode == "HOLD"
        assert not last.drones[2].spraying
        assert last.drones[2].position.z > 0.1  # it took off with the others and hovers where it was lost
        assert last.drones[0].position.z > last.drones[2].position.z
    assert "drone 2" in proc.output()
    assert "lost" in proc.output()


def test_ros_lockstep_run_reproduces_the_offline_core_run(tmp_path: Path, drivers: list[Driver]) -> None:
    n, n_steps, seed = 2, 400, 5
    trajs = mission_trajectories(n)
    ctrls = [HoverTrackController(VP) for _ in range(n)]

    def policy(k: int, drones: list[Any]) -> dict[int, ControlCommand] | None:
        if k >= n_steps:
            return None
        t_k = k / 100.0
        return {i: ctrls[i].update(t_k, state_from_msg(drones[i]), trajs[i].sample(t_k)) for i in range(n)}

    driver = Driver(n, policy)
    drivers.append(driver)
    homes = default_homes_m(n)
    with _sim(tmp_path, "sim", n_drones=n, seed=seed, initial_positions=homes.reshape(-1).tolist(),
              state_transport="fleet") as proc:
        assert driver.spin_until(lambda: driver.last_step >= n_steps, 60.0), proc.output()
    offline = run_lockstep(FleetSim(VP, DisturbanceConfig(seed=seed), n, homes),
                           [HoverTrackController(VP) for _ in range(n)], trajs, n_steps)
    ros = np.array([[[d.position.x, d.position.y, d.position.z] for d in driver.fleet_states[k].drones]
                    for k in range(n_steps + 1)])
    assert offline.position_m[-1, :, 2].min() > 1.0  # it flew
    np.testing.assert_allclose(ros, offline.position_m, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(ros, offline.position_m)  # in fact bit-identical (float64 end to end)
    assert all(driver.drone_states[i] == [] for i in range(n))  # state_transport=fleet


@pytest.mark.realtime  # the sim steps on the wall clock: run alone
def test_realtime_silent_drone_holds(tmp_path: Path, drivers: list[Driver]) -> None:
    driver = Driver(2, lambda _k, _s: {0: _hover_cmd()})
    drivers.append(driver)
    with _sim(tmp_path, "sim", n_drones=2, lockstep=False, command_timeout_s=0.5) as proc:

        def holding() -> list[bool]:
            return [bool(d.holding) for d in driver.fleet_states[driver.last_step].drones]

        # the sim steps on the wall clock whatever the commands; drone 0 is commanded once discovery is done
        assert driver.spin_until(lambda: driver.last_step >= 150 and holding() == [False, True], 30.0), proc.output()
        k = driver.last_step
        driver.spin_for(1.0)
        assert driver.last_step > k + 50  # wall-clock stepping goes on without drone 1
        # still so (eventually: on a loaded machine this test's own answers may lag past the timeout)
        assert driver.spin_until(lambda: holding() == [False, True], 10.0)
    assert proc.output().count("drone 1: no command") == 1  # logged once


def test_bad_commands_are_refused_counted_and_the_sim_keeps_running(tmp_path: Path,
                                                                    drivers: list[Driver]) -> None:
    driver = Driver(1, lambda _k, _s: {0: _hover_cmd()})
    drivers.append(driver)
    nan_cmd = DroneCommand(drone_id=0, step=0, collective_thrust=float("nan"))
    unknown = DroneCommand(drone_id=7, step=0, collective_thrust=300.0)
    vehicle = tmp_path / "vehicle.yaml"
    vehicle.write_text("vehicle:\n  dry_mass_kg: 22.0\n  tank_volume_l: 10.0\n", encoding="utf-8")
    with _sim(tmp_path, "sim", n_drones=1, lockstep_drone_timeout_s=0.0, vehicle_file=str(vehicle),
              **{"vehicle.tank_volume_l": 12.0}) as proc:
        assert driver.spin_until(lambda: driver.last_step >= 0, 20.0), proc.output()
        refusals = ("refused a command with NaN/inf for drone 0", "refused a command for unknown drone id 7",
                    "refused a command for drone 7 on /drone_0/command")

        def bad_commands_refused() -> bool:
            # published again until the sim has logged each refusal: a message sent before every
            # subscription matched (a loaded machine, parallel tests) is lost, not refused
            driver.drone_pubs[0].publish(nan_cmd)
            driver.drone_pubs[0].publish(unknown)
            driver.fleet_pub.publish(FleetCommand(step=0, commands=[unknown, nan_cmd]))
            return all(r in proc.output() for r in refusals)

        assert driver.spin_until(bad_commands_refused, 20.0), proc.output()
        assert driver.spin_until(lambda: driver.last_step >= 50, 20.0), proc.output()
        assert proc.poll() is None
        state = driver.fleet_states[driver.last_step].drones[0]
        assert np.isfinite(state.position.z)
        assert (state.mass_kg, state.tank_l) == (34.0, 12.0)  # the file, then the parameter over it
    out = proc.output()
    assert all(r in out for r in refusals)


@pytest.mark.parametrize(
    ("params", "match"),
    [({"vehicle.dry_mass_kg": -1.0}, "dry_mass_kg"), ({"integration_rate_hz": 0.0}, "integration_rate_hz"),
     ({"vehicle.inertia_dry_kgm2": [2.0, -2.0, 3.0]}, "inertia_dry_kgm2")],
)
def test_non_physical_parameters_stop_the_node(tmp_path: Path, params: dict[str, object], match: str) -> None:
    with _sim(tmp_path, "bad", **params) as proc:
        code = proc.wait(30.0)
    assert code == 2
    assert "does not start" in proc.output()
    assert match in proc.output()


def test_bad_vehicle_file_stops_the_node(tmp_path: Path) -> None:
    path = tmp_path / "vehicle.yaml"
    path.write_text("vehicle:\n  dry_mass_kg: 0\n", encoding="utf-8")
    with _sim(tmp_path, "badfile", vehicle_file=str(path)) as proc:
        code = proc.wait(30.0)
    assert code == 2
    assert str(path) in proc.output()

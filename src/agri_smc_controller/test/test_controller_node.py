"""controller_node and controller_container as processes, in lockstep with sim_node.

The test process plays the formation (publishes each drone's reference, transient
local) and watches states and commands. Checked: before a reference nothing is
answered and the sim stays at step 0; then exactly one command per state, in step
order (a re-sent state gets the identical command); the drone takes off.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from agri_common.launch import NodeProcess, node_argv, ros_param_args
from agri_common.msg_convert import trajectory_to_msg
from agri_common.trajectory import Trajectory
from agri_msgs.msg import DroneCommand, DroneState, FleetCommand, FleetState, MissionStatus
from agri_msgs.msg import Trajectory as TrajectoryMsg

pytestmark = pytest.mark.graph
QOS = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE)  # the watcher must not drop any
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
STEPS = 300
HOVER_S = 60.0
"""Hover of the container test's references (s): longer than a late watcher's join."""


class Watcher:
    """A node in the test process recording what it subscribes to."""

    def __init__(self) -> None:
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node("watcher", context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.log: dict[str, list[Any]] = {}

    def record(self, msg_type: Any, topic: str) -> list[Any]:
        out: list[Any] = []
        self.log[topic] = out
        self.node.create_subscription(msg_type, topic, out.append, QOS)
        return out

    def spin_until(self, done: Callable[[], bool], timeout_s: float) -> bool:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)
            if done():
                return True
        return False

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)


@pytest.fixture
def watcher() -> Iterator[Watcher]:
    w = Watcher()
    yield w
    w.close()


def sim_args(n: int, transport: str) -> list[str]:
    homes = [float(v) for i in range(n) for v in (6.0 * i, 0.0, 0.0)]
    return ros_param_args({"n_drones": n, "state_transport": transport, "lockstep_drone_timeout_s": 0.0,
                           "initial_positions": homes, "resend_period_s": 0.2}, name="sim")


def publish_references(w: Watcher, trajs: list[Trajectory]) -> list[Any]:
    pubs = []
    for i, traj in enumerate(trajs):
        pub = w.node.create_publisher(TrajectoryMsg, f"/drone_{i}/reference", LATCHED)
        pub.publish(trajectory_to_msg(traj.with_ids(i)))
        pubs.append(pub)
    return pubs


def check_one_command_per_step(commands: list[Any]) -> list[int]:
    """Steps in arrival order must be 0, 1, 2, ... with repeats only of the identical command."""
    first: dict[int, Any] = {}
    order: list[int] = []
    for c in commands:
        k = int(c.step)
        if k in first:
            assert c == first[k], f"step {k} answered twice with different commands"
            continue
        first[k] = c
        order.append(k)
    assert order == list(range(len(order)))
    return order


def test_controller_node_in_lockstep_with_sim_node(tmp_path: Path, watcher: Watcher,
                                                   mission_traj: Callable[..., Trajectory]) -> None:
    commands = watcher.record(DroneCommand, "/drone_0/command")
    states = watcher.record(DroneState, "/drone_0/state")
    status = watcher.record(MissionStatus, "/drone_0/mission_status")
    sim = NodeProcess(node_argv("agri_sim", "sim_node", ros_args=sim_args(1, "drone")), tmp_path / "sim.log")
    ctl = NodeProcess(node_argv("agri_smc_controller", "controller_node",
                                ros_args=ros_param_args({"drone_id": 0, "status_rate_hz": 5.0},
                                                        namespace="/drone_0")), tmp_path / "ctl.log")
    with sim, ctl:
        # No reference yet: the sim republishes state 0 and nobody answers.
        assert watcher.spin_until(lambda: len(states) >= 3, 30.0), sim.output() + ctl.output()
        watcher.spin_until(lambda: False, 1.0)
        assert not commands
        assert {int(s.step) for s in states} == {0}
        publish_references(watcher, [mission_traj(hover_s=5.0)])
        assert watcher.spin_until(lambda: len({int(c.step) for c in commands}) >= STEPS
                                  and any(int(s.step) >= STEPS - 1 for s in states), 60.0), ctl.output()
    order = check_one_command_per_step(commands)
    assert len(order) >= STEPS
    assert {int(s.step) for s in states} >= set(range(STEPS))
    z = [s.position.z for s in states if int(s.step) == STEPS - 1]
    assert z
    assert z[0] > 1.5  # took off: the command loop closes through ROS
    assert status
    assert status[-1].drone_id == 0


def test_controller_container_answers_each_fleet_state(tmp_path: Path, watcher: Watcher,
                                                       mission_traj: Callable[..., Trajectory]) -> None:
    fleet_cmds = watcher.record(FleetCommand, "/fleet/command")
    fleet_states = watcher.record(FleetState, "/fleet/state")
    status = {i: watcher.record(MissionStatus, f"/drone_{i}/mission_status") for i in range(2)}
    # A long hover: the sim does not wait for this watcher, whose /fleet/state subscription may
    # match only ~1500 steps into the run on a loaded machine; the drones must still be seen
    # airborne.
    publish_references(watcher, [mission_traj(hover_s=HOVER_S), mission_traj(hover_s=HOVER_S)])
    sim = NodeProcess(node_argv("agri_sim", "sim_node", ros_args=sim_args(2, "fleet")), tmp_path / "sim.log")
    ctl = NodeProcess(node_argv("agri_smc_controller", "controller_container",
                                ros_args=ros_param_args({"drone_ids": [0, 1], "status_rate_hz": 5.0})),
                      tmp_path / "container.log")
    with sim, ctl:
        assert watcher.spin_until(lambda: len({int(c.step) for c in fleet_cmds}) >= STEPS
                                  and any(int(s.step) >= STEPS - 1 for s in fleet_states), 60.0), ctl.output()
        watcher.spin_until(lambda: all(status[i] for i in range(2)), 5.0)
    for c in fleet_cmds:
        assert all(int(d.step) == int(c.step) for d in c.commands)
    for i in range(2):  # per drone: one command per step, in step order (a fleet message may repeat one)
        order = check_one_command_per_step([d for c in fleet_cmds for d in c.commands if int(d.drone_id) == i])
        assert len(order) >= STEPS
    # Airborne: every recorded state from 2 s (reference z 2 m) to the end of the hover at 3 m
    # has both drones above 1.5 m (neither "state 299" nor "the latest state" is reliably
    # recorded: the watcher may join late, and the sim steps on while the test stops).
    window = (200, round(100 * (3.0 + HOVER_S)))
    airborne = [s for s in fleet_states if window[0] <= int(s.step) <= window[1]]
    seen = sorted({int(s.step) for s in fleet_states})
    assert airborne, f"no state recorded in steps {window} (first recorded: {seen[:3]})"
    assert all(d.position.z > 1.5 for s in airborne for d in s.drones)
    assert all(status[i] for i in range(2))

"""The sim's start gate (``wait_for_subscribers``): state 0 waits until the named nodes listen.

Core: which wanted names are missing, and the parameter checks. Graph: a sim_node
with a gate publishes nothing while the named node is absent (a controller alone
does not open it), starts at step 0 once that node subscribes to every state
topic, and opens anyway after its timeout, saying so.
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy

from agri_common.launch import NodeProcess, node_argv, ros_param_args
from agri_common.vehicle import VehicleParams
from agri_msgs.msg import DroneState, FleetState
from agri_sim.errors import SimConfigError
from agri_sim.node_config import build_config, missing_subscribers, parameter_specs

QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
TOPICS = ["/fleet/state", "/drone_0/state"]


def test_missing_subscribers_matches_names_and_qualified_names_on_every_topic() -> None:
    subs = {"/fleet/state": [("/", "recorder"), ("/drone_0", "controller")], "/drone_0/state": [("/", "recorder")]}
    assert missing_subscribers((), subs) == []
    assert missing_subscribers(("recorder",), subs) == []
    assert missing_subscribers(("/recorder",), subs) == []
    assert missing_subscribers(("controller",), subs) == ["controller"]  # absent from /drone_0/state
    assert missing_subscribers(("/drone_0/controller",), {"/fleet/state": subs["/fleet/state"]}) == []
    assert missing_subscribers(("/drone_1/controller", "recorder"), subs) == ["/drone_1/controller"]
    assert missing_subscribers(("recorder",), {"/fleet/state": []}) == ["recorder"]


def _values(**over: object) -> dict[str, object]:
    values: dict[str, object] = {s.name: s.default for s in parameter_specs(VehicleParams(), 2)}
    values.update(n_drones=2, initial_positions=[], **over)
    return values


def test_gate_parameters_are_validated() -> None:
    cfg = build_config(_values(wait_for_subscribers=["recorder", "/x/watch"]))
    assert cfg.wait_for_subscribers == ("recorder", "/x/watch")
    assert cfg.wait_for_subscribers_timeout_s == 30.0
    assert build_config(_values(wait_for_subscribers=None)).wait_for_subscribers == ()
    with pytest.raises(SimConfigError, match="wait_for_subscribers"):
        build_config(_values(wait_for_subscribers=["recorder", ""]))
    with pytest.raises(SimConfigError, match="wait_for_subscribers_timeout_s"):
        build_config(_values(wait_for_subscribers_timeout_s=-1.0))


class Listener:
    """A node of this process that takes /fleet/state and /drone_0/state and counts the steps seen."""

    def __init__(self, name: str, topics: list[str]) -> None:
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx)
        self.node = rclpy.create_node(name, context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.steps: set[int] = set()
        for topic in topics:
            kind = FleetState if topic == "/fleet/state" else DroneState
            self.node.create_subscription(kind, topic, lambda m: self.steps.add(int(m.step)), QOS)

    def spin_for(self, duration_s: float) -> None:
        end = time.monotonic() + duration_s
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)


def _sim(tmp_path: Path, **params: object) -> NodeProcess:
    argv = node_argv("agri_sim", "sim_node", ros_args=ros_param_args({"n_drones": 1, **params}))
    return NodeProcess(argv, tmp_path / "sim.log")


@pytest.mark.graph
def test_state_zero_waits_for_the_named_subscriber(tmp_path: Path) -> None:
    other = Listener("someone_else", TOPICS)
    late: Listener | None = None
    try:
        with _sim(tmp_path, wait_for_subscribers=["late_watch"], wait_for_subscribers_timeout_s=0.0) as proc:
            # up (it said so) and discovered (its publishers seen here), then silent for 2 s more
            end = time.monotonic() + 120.0  # a loaded machine took > 4 s to start it
            while ("start gate" not in proc.output() or other.node.count_publishers("/fleet/state") < 1) \
                    and time.monotonic() < end:
                other.spin_for(0.1)
            assert "start gate" in proc.output(), proc.output()
            assert other.node.count_publishers("/fleet/state") >= 1, "the sim's publisher was never discovered"
            other.spin_for(2.0)
            assert other.steps == set(), proc.output()
            late = Listener("late_watch", TOPICS[:1])  # on /fleet/state only: not enough
            end = time.monotonic() + 2.0
            while time.monotonic() < end:
                late.spin_for(0.05)
                other.spin_for(0.05)
            assert other.steps == set(), proc.output()
            assert late.steps == set(), proc.output()
            late.close()
            late = Listener("late_watch", TOPICS)
            end = time.monotonic() + 30.0
            while 0 not in late.steps and time.monotonic() < end:
                late.spin_for(0.05)
            assert 0 in late.steps, proc.output()  # the very first state, however late it matched
            assert "start gate open" in proc.output()
    finally:
        other.close()
        if late is not None:
            late.close()


@pytest.mark.graph
def test_the_gate_opens_after_its_timeout(tmp_path: Path) -> None:
    watch = Listener("watch", TOPICS)
    try:
        with _sim(tmp_path, wait_for_subscribers=["nobody"], wait_for_subscribers_timeout_s=1.0) as proc:
            end = time.monotonic() + 30.0
            while 0 not in watch.steps and time.monotonic() < end:
                watch.spin_for(0.05)
            assert 0 in watch.steps, proc.output()
            assert "did not subscribe" in proc.output()
    finally:
        watch.close()

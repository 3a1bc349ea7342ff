"""Graph tests of planner_node (started as a separate process): it publishes the plan
latched, a late subscriber still receives it, a parameter change replans, an invalid
value is rejected, and a bad field file leaves it running and silent until corrected."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from agri_common.launch import NodeProcess, node_argv, ros_param_args

CONFIG = Path(__file__).resolve().parents[1] / "config"
GOOD_FIELD = CONFIG / "paper_field_test.yaml"
TOPICS = ("/fleet/leader_trajectory", "/fleet/leader_path", "/fleet/field", "/fleet/field_markers", "/fleet/plan_info")

pytestmark = pytest.mark.graph


class Probe:
    """A test-side node: latched subscriptions and a SetParameters client."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("planner_probe", context=self.context)
        self.executor = rclpy.executors.SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.TRANSIENT_LOCAL)

    def subscribe(self, topic: str) -> list[Any]:
        """Subscribe with the latched QoS; messages collect in the returned list."""
        from nav_msgs.msg import Path as PathMsg
        from visualization_msgs.msg import MarkerArray

        from agri_msgs.msg import Field, PlanInfo, Trajectory

        types = {"/fleet/leader_trajectory": Trajectory, "/fleet/leader_path": PathMsg, "/fleet/field": Field,
                 "/fleet/field_markers": MarkerArray, "/fleet/plan_info": PlanInfo}
        box: list[Any] = []
        self.node.create_subscription(types[topic], topic, box.append, self.qos)
        return box

    def spin_until(self, done: Callable[[], bool], timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if done():
                return True
            self.executor.spin_once(timeout_sec=0.05)
        return done()

    def set_parameter(self, name: str, value: Any) -> Any:
        """Call /planner/set_parameters; returns the SetParametersResult."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        client = self.node.create_client(SetParameters, "/planner/set_parameters")
        assert self.spin_until(client.service_is_ready, 20.0), "set_parameters service not available"
        future = client.call_async(SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()]))
        assert self.spin_until(future.done, 20.0), "set_parameters call timed out"
        return future.result().results[0]

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


@pytest.fixture
def probe() -> Iterator[Probe]:
    p = Probe()
    yield p
    p.close()


def _start(tmp_path: Path, field_file: Path, **params: object) -> NodeProcess:
    argv = node_argv("agri_planner", "planner_node", ros_args=ros_param_args({"field_file": str(field_file), **params}))
    return NodeProcess(argv, tmp_path / "planner_node.log")  # started by the with block


def test_publishes_latched_late_subscriber_and_replans(tmp_path: Path, probe: Probe) -> None:
    from agri_msgs.msg import Trajectory

    with _start(tmp_path, GOOD_FIELD, method="apf") as proc:
        boxes = {t: probe.subscribe(t) for t in TOPICS}
        assert probe.spin_until(lambda: all(boxes.values()), 60.0), proc.output()
        traj = boxes["/fleet/leader_trajectory"][0]
        assert traj.drone_id == Trajectory.LEADER_ID
        assert traj.plan_id == 1
        assert (traj.header.stamp.sec, traj.header.stamp.nanosec) == (0, 0)
        assert len(traj.points) > 1000
        assert {p.phase for p in traj.points} == {3, 4}  # SPRAY and TURN
        info = boxes["/fleet/plan_info"][0]
        assert info.method == "apf"
        assert info.reached
        assert info.planning_time_s > 0
        assert len(boxes["/fleet/field"][0].obstacles) == 3
        assert len(boxes["/fleet/leader_path"][0].poses) > 100

        late = probe.subscribe("/fleet/leader_trajectory")
        assert probe.spin_until(lambda: bool(late), 20.0)
        assert late[0].plan_id == 1

        rejected = probe.set_parameter("n_drones", 0)
        assert not rejected.successful
        assert "n_drones" in rejected.reason

        result = probe.set_parameter("method", "astar")
        assert result.successful, result.reason
        infos = boxes["/fleet/plan_info"]
        assert probe.spin_until(lambda: any(i.plan_id == 2 for i in infos), 60.0), proc.output()
        assert [i.method for i in infos if i.plan_id == 2] == ["astar"]
        trajs = boxes["/fleet/leader_trajectory"]
        assert probe.spin_until(lambda: any(t.plan_id == 2 for t in trajs), 20.0)
        assert not any(i.plan_id == 3 for i in infos)  # the rejected value did not replan
        assert proc.poll() is None


def test_bad_field_file_leaves_it_running_and_silent(tmp_path: Path, probe: Probe) -> None:
    bad = tmp_path / "broken.yaml"
    bad.write_text("boundary: [[0, 0], [150, 0]]\n", encoding="utf-8")
    with _start(tmp_path, bad) as proc:
        boxes = {t: probe.subscribe(t) for t in TOPICS}
        assert probe.spin_until(lambda: "no plan" in proc.output(), 60.0), proc.output()
        assert str(bad) in proc.output()
        assert "at least 3 vertices" in proc.output()
        probe.spin_until(lambda: any(boxes.values()), 2.0)
        assert not any(boxes.values())
        assert proc.poll() is None

        result = probe.set_parameter("field_file", str(GOOD_FIELD))
        assert result.successful, result.reason
        assert probe.spin_until(lambda: bool(boxes["/fleet/leader_trajectory"]), 60.0), proc.output()
        assert boxes["/fleet/leader_trajectory"][0].plan_id == 1
        assert proc.poll() is None

"""Graph tests of formation_node: transient-local delivery to a late subscriber, refusals."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
import rclpy
import yaml
from nav_msgs.msg import Path as PathMsg
from rclpy.node import Node

from agri_common.launch import NodeProcess, node_argv, ros_param_args
from agri_common.msg_convert import trajectory_from_msg, trajectory_to_msg
from agri_formation.demo_leader import boustrophedon_leader
from agri_msgs.msg import Trajectory as TrajectoryMsg

pytestmark = pytest.mark.graph

N_DRONES = 5
FIELD = {
    "name": "paper-simulation", "keepout_margin_m": 1.0, "boundary": [[0, 0], [150, 0], [150, 90], [0, 90]],
    "obstacles": [{"name": "tree", "center": [20, 3], "radius_m": 3.0},
                  {"name": "water_tower", "center": [60, 57], "radius_m": 7.5},
                  {"name": "pylon", "center": [120, 85], "radius_m": 5.0}],
}


def _latched() -> rclpy.qos.QoSProfile:
    from agri_formation.formation_node import LATCHED_QOS

    return LATCHED_QOS


def _spin_until(node: Node, done: Callable[[], bool], wait_s: float) -> bool:
    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
        if done():
            return True
    return done()


@pytest.fixture(scope="module")
def ros() -> Iterator[None]:
    rclpy.init()
    try:
        yield
    finally:
        rclpy.try_shutdown()


@pytest.fixture
def formation(ros: None, tmp_path: Path) -> Iterator[NodeProcess]:
    field_file = tmp_path / "field.yaml"
    field_file.write_text(yaml.safe_dump(FIELD), encoding="utf-8")
    argv = node_argv("agri_formation", "formation_node",
                     ros_args=ros_param_args({"field_file": str(field_file), "n_drones": N_DRONES}))
    with NodeProcess(argv, tmp_path / "formation.log") as proc:
        yield proc


def _leader_msg(lanes: tuple[float, ...], plan_id: int) -> TrajectoryMsg:
    return trajectory_to_msg(boustrophedon_leader((0.0, 150.0), lanes, plan_id=plan_id))


def test_late_subscriber_gets_every_reference_and_refusals_publish_nothing(formation: NodeProcess) -> None:
    pub_node = rclpy.create_node("leader_source")
    pub = pub_node.create_publisher(TrajectoryMsg, "/fleet/leader_trajectory", _latched())
    pub.publish(_leader_msg((15.0,), plan_id=7))
    # Wait for the node to have published (its log says so), then subscribe late.
    assert _spin_until(pub_node, lambda: "plan 7:" in formation.output(), 60.0), formation.output()
    sub_node = rclpy.create_node("late_subscriber")
    got: dict[int, TrajectoryMsg] = {}
    paths: dict[int, PathMsg] = {}
    for i in range(N_DRONES):
        sub_node.create_subscription(TrajectoryMsg, f"/drone_{i}/reference",
                                     lambda m, i=i: got.__setitem__(i, m), _latched())
        sub_node.create_subscription(PathMsg, f"/drone_{i}/path", lambda m, i=i: paths.__setitem__(i, m), _latched())
    assert _spin_until(sub_node, lambda: len(got) == N_DRONES and len(paths) == N_DRONES, 30.0)
    trajs = {i: trajectory_from_msg(m) for i, m in got.items()}
    for i, tr in trajs.items():
        assert tr.drone_id == i
        assert tr.plan_id == 7
        assert got[i].header.stamp.sec == 0
        assert got[i].header.stamp.nanosec == 0
        assert got[i].header.frame_id == "map"
        np.testing.assert_array_equal(tr.t_s, trajs[0].t_s)
    lanes = [float(np.median(trajs[i].position_m[trajs[i].spray, 1])) for i in range(N_DRONES)]
    np.testing.assert_allclose(lanes, [3.0, 9.0, 15.0, 21.0, 27.0], atol=1e-6)

    # Impossible plan: a leader along y = 3 puts drones 12 m outside the field.
    pub.publish(_leader_msg((3.0,), plan_id=8))
    # Malformed plan: time does not increase.
    bad = _leader_msg((15.0,), plan_id=9)
    bad.points[5].time_from_start = bad.points[4].time_from_start
    pub.publish(bad)
    assert _spin_until(pub_node, lambda: "plan 9" in formation.output(), 60.0), formation.output()
    log = formation.output()
    assert "refused plan 8" in log
    assert "field plus margin" in log
    assert "refused leader trajectory (plan 9)" in log
    assert "does not strictly increase" in log
    # Nothing was published for the refused plans: a new late subscriber still gets plan 7.
    again: dict[int, TrajectoryMsg] = {}
    sub2 = rclpy.create_node("later_subscriber")
    sub2.create_subscription(TrajectoryMsg, "/drone_0/reference", lambda m: again.__setitem__(0, m), _latched())
    assert _spin_until(sub2, lambda: 0 in again, 30.0)
    assert again[0].plan_id == 7
    assert formation.poll() is None  # still running

    # A new valid plan is fanned out again.
    pub.publish(_leader_msg((15.0,), plan_id=10))
    again.clear()
    assert _spin_until(sub2, lambda: again.get(0) is not None and again[0].plan_id == 10, 60.0), formation.output()
    for n in (pub_node, sub_node, sub2):
        n.destroy_node()



def test_field_from_the_topic_and_a_leader_that_came_first(ros: None, tmp_path: Path) -> None:
    """Without field_file the node waits for /fleet/field, then fans out the held leader."""
    from agri_common.field import field_from_dict
    from agri_common.msg_convert import field_to_msg
    from agri_msgs.msg import Field as FieldMsg

    argv = node_argv("agri_formation", "formation_node",
                     ros_args=ros_param_args({"n_drones": 3, "home_y_m": -20.0}, name="formation_topic"))
    with NodeProcess(argv, tmp_path / "formation_topic.log") as proc:
        node = rclpy.create_node("topic_source")
        leader_pub = node.create_publisher(TrajectoryMsg, "/fleet/leader_trajectory", _latched())
        field_pub = node.create_publisher(FieldMsg, "/fleet/field", _latched())
        got: dict[int, TrajectoryMsg] = {}
        for i in range(3):
            node.create_subscription(TrajectoryMsg, f"/drone_{i}/reference",
                                     lambda m, i=i: got.__setitem__(i, m), _latched())
        small = {"name": "small", "keepout_margin_m": 1.0, "boundary": [[0, 0], [60, 0], [60, 18], [0, 18]],
                 "obstacles": [{"name": "pole", "center": [30, 3], "radius_m": 1.5}]}
        leader_pub.publish(trajectory_to_msg(boustrophedon_leader((0.0, 60.0), (9.0,), plan_id=21)))
        assert _spin_until(node, lambda: "waiting for /fleet/field" in proc.output(), 30.0), proc.output()
        field_pub.publish(field_to_msg(field_from_dict(small)))
        assert _spin_until(node, lambda: len(got) == 3, 60.0), proc.output()
        trajs = {i: trajectory_from_msg(m) for i, m in got.items()}
        assert {t.plan_id for t in trajs.values()} == {21}
        low = trajs[0].position_m
        assert np.min(np.hypot(low[:, 0] - 30.0, low[:, 1] - 3.0)) >= 2.5 - 1e-6  # detoured round the pole
        assert np.max(np.abs(low[:, 1] - 3.0)[trajs[0].spray]) > 1.0
        assert low[0, 1] == pytest.approx(-20.0)  # home line from the parameter
        node.destroy_node()

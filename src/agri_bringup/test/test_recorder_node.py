"""Graph tests of recorder_node: it records topics that appear while it runs, with
their QoS; SIGTERM closes the bag completely and loses nothing; SIGKILL loses at
most about 1 s, which ``repair_bag`` recovers. A small publisher (this file run as
a script) feeds it.

The publisher stamps each DroneState with its wall publish time, so the data lost
by a SIGKILL is measured in message stamps (no timed assert on performance).
"""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

import pytest

from agri_analysis.bag_io import BagReader
from agri_analysis.bag_repair import repair_bag
from agri_common.launch import NodeProcess, node_argv, ros_param_args

HERE = Path(__file__).resolve()
RATE_HZ = 100.0
N_COUNTED = 300  # 3 s at 100 Hz


def _wait_for(proc: NodeProcess, text: str, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while text not in proc.output():
        if proc.poll() is not None or time.monotonic() > deadline:
            raise AssertionError(f"never saw {text!r}; output:\n{proc.output()}")
        time.sleep(0.05)


def _recorder(bag: Path, log: Path) -> NodeProcess:
    args = ros_param_args({"bag_path": str(bag), "exclude_regex": "^/(rosout|parameter_events)$"})
    return NodeProcess(node_argv("agri_bringup", "recorder_node", ros_args=args), log)


def _publisher(mode: str, log: Path) -> NodeProcess:
    return NodeProcess([sys.executable, str(HERE), mode], log)


@pytest.mark.graph
def test_sigterm_closes_the_bag_and_loses_nothing(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    rec = _recorder(bag, tmp_path / "rec.log").start()
    pub = _publisher("count", tmp_path / "pub.log").start()
    try:
        _wait_for(pub, "done", 60.0)  # every message acknowledged by the recorder's readers (reliable QoS)
        rec.send(signal.SIGTERM)  # which drains what they hold before it closes the bag
        assert rec.wait(15.0) == 0, rec.output()
    finally:
        pub.stop()
        rec.stop()
    assert (bag / "metadata.yaml").is_file()
    with BagReader(bag) as r:
        topics = {t.name: t for t in r.summary().topics}
        steps = [m.step for _, _, m in r.messages(["/drone_0/state"])]
        late = [m.step for _, _, m in r.messages(["/late/state"])]
    assert steps == list(range(N_COUNTED))
    first_late = int(pub.output().split("late from ")[1].split()[0])
    assert late == list(range(first_late, N_COUNTED))  # a topic that appeared while recording
    assert topics["/fleet/field"].count == 1
    assert topics["/fleet/field"].offered_qos[0].durability.name == "TRANSIENT_LOCAL"
    assert topics["/clock"].offered_qos[0].reliability.name == "BEST_EFFORT"
    assert topics["/drone_0/state"].msgtype == "agri_msgs/msg/DroneState"


@pytest.mark.graph
def test_sigkill_loses_at_most_about_a_second(tmp_path: Path) -> None:
    bag = tmp_path / "bag"
    rec = _recorder(bag, tmp_path / "rec.log").start()
    pub = _publisher("stream", tmp_path / "pub.log").start()
    try:
        _wait_for(pub, "subscribed", 60.0)
        time.sleep(3.0)
        t_kill = time.time()
        rec.send(signal.SIGKILL)
        rec.wait(10.0)
    finally:
        pub.stop()
        rec.stop()
    assert not (bag / "metadata.yaml").exists()
    res = repair_bag(bag)
    with BagReader(res.output) as r:
        states = [m for _, _, m in r.messages(["/drone_0/state"])]
    steps = [m.step for m in states]
    assert len(steps) > 100
    assert steps == list(range(steps[0], steps[0] + len(steps)))  # nothing lost in the middle
    last_stamp = states[-1].header.stamp.sec + states[-1].header.stamp.nanosec * 1e-9
    assert t_kill - last_stamp <= 1.0, f"lost {t_kill - last_stamp:.3f} s"


def _publisher_main(mode: str) -> None:
    """Wait for a subscriber on /drone_0/state, then publish it at 100 Hz with /clock
    and a latched /fleet/field; a new topic /late/state appears at step 10 and is
    published once matched. ``count``: stop after N_COUNTED steps and print
    ``done``; ``stream``: go on. Runs until SIGINT/SIGTERM."""
    import rclpy
    from rclpy.duration import Duration
    from rclpy.executors import ExternalShutdownException
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from shapely.geometry import box

    from agri_common.field import Field, Obstacle
    from agri_common.msg_convert import field_to_msg, seconds_to_time
    from agri_msgs.msg import DroneState

    rclpy.init()
    node = rclpy.create_node("test_publisher")
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    field_pub = node.create_publisher(type(field_to_msg(Field(box(0, 0, 10, 10)))), "/fleet/field", latched)
    field_pub.publish(field_to_msg(Field(box(0, 0, 50, 30), (Obstacle("pole", (20, 10), 1.5),))))
    state_pub = node.create_publisher(DroneState, "/drone_0/state", 10)
    clock_pub = node.create_publisher(
        Clock, "/clock", QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    )
    late: list[object] = []
    late_from: list[int] = []
    step = [0]
    while state_pub.get_subscription_count() == 0 or field_pub.get_subscription_count() == 0:
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(0.5)  # the recorder matches /clock too
    print("subscribed", flush=True)

    def tick() -> None:
        if mode == "count" and step[0] >= N_COUNTED:
            if step[0] == N_COUNTED:
                # no sleep for the last messages' travel: the recorder's readers acknowledge them
                for pub in (state_pub, *late):
                    if not pub.wait_for_all_acked(Duration(seconds=20.0)):  # type: ignore[attr-defined]
                        print("not acknowledged", flush=True)
                        return
                print("done", flush=True)
                step[0] += 1
            return
        msg = DroneState()
        msg.step = step[0]
        msg.header.stamp = seconds_to_time(time.time())
        msg.position.x = 0.01 * step[0]
        state_pub.publish(msg)
        clock_pub.publish(Clock(clock=seconds_to_time(step[0] / RATE_HZ)))
        if not late and step[0] == 10:  # a topic that appears while the recorder runs
            late.append(node.create_publisher(DroneState, "/late/state", 10))
        if late and (late_from or late[0].get_subscription_count() > 0):  # type: ignore[attr-defined]
            if not late_from:
                late_from.append(step[0])
                print(f"late from {step[0]}", flush=True)
            late[0].publish(msg)  # type: ignore[attr-defined]
        step[0] += 1

    node.create_timer(1.0 / RATE_HZ, tick)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()


if __name__ == "__main__":
    _publisher_main(sys.argv[1] if len(sys.argv) > 1 else "stream")

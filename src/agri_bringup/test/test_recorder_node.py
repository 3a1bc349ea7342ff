"""Graph tests of recorder_node: it records topics that appear while it runs, with
their QoS; SIGTERM closes the bag completely; SIGKILL loses at most about 1 s,
which ``repair_bag`` recovers. A small publisher (this file run as a script) feeds it.

The publisher stamps each DroneState with its wall publish time, so the data lost
by a SIGKILL is measured in message stamps (not with a timed assert).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve()
RATE_HZ = 100.0


def _publisher_main(late_after_s: float) -> None:
    """Publish /drone_0/state at 100 Hz, a latched /fleet/field, /clock, and after
    ``late_after_s`` a new topic /late/state. Runs until SIGINT/SIGTERM."""
    import rclpy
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
    t_start = time.monotonic()
    step = [0]

    def tick() -> None:
        msg = DroneState()
        msg.step = step[0]
        msg.header.stamp = seconds_to_time(time.time())
        msg.position.x = 0.01 * step[0]
        state_pub.publish(msg)
        clock_pub.publish(Clock(clock=seconds_to_time(step[0] / RATE_HZ)))
        if not late and time.monotonic() - t_start >= late_after_s:
            late.append(node.create_publisher(DroneState, "/late/state", 10))
        if late:
            late[0].publish(msg)  # type: ignore[attr-defined]
        step[0] += 1

    node.create_timer(1.0 / RATE_HZ, tick)
    print("publishing", flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()


if __name__ == "__main__":
    _publisher_main(float(sys.argv[1]) if len(sys.argv) > 1 else 1.0)

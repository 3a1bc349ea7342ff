"""Sender and receiver of every agri_msgs message, for the cross-process smoke test.

    python msg_exchange.py send      # publishes one of each message, repeatedly
    python msg_exchange.py receive   # waits for one of each, checks every field, exits 0

Topics use transient-local, reliable QoS so the receiver gets them whatever the
start order. The receiver prints "OK <type>" per checked type and exits 1 on a
mismatch, 3 on a timeout.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

import rclpy
from geometry_msgs.msg import Point32, Polygon
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from agri_msgs.msg import (
    DroneCommand,
    DroneState,
    Field,
    FleetCommand,
    FleetState,
    MissionStatus,
    Obstacle,
    PlanInfo,
    Trajectory,
    TrajectoryPoint,
)


def make_messages() -> dict[str, Any]:
    pt = TrajectoryPoint()
    pt.time_from_start.sec, pt.time_from_start.nanosec = 12, 500_000_000
    pt.position.x, pt.position.y, pt.position.z = 1.5, -2.25, 5.0
    pt.velocity.x, pt.acceleration.z, pt.yaw, pt.yaw_rate = 3.0, -0.5, 1.25, 0.125
    pt.spray, pt.phase = True, TrajectoryPoint.PHASE_SPRAY
    traj = Trajectory(drone_id=3, plan_id=42, points=[pt, pt])
    traj.header.frame_id = "map"
    st = DroneState(drone_id=2, step=1234, mass_kg=37.5, tank_l=13.5, spraying=True, armed=True,
                    mode="GUIDED", link_ok=True, healthy=True, holding=False, landed=False)
    st.position.x, st.velocity.y, st.attitude.z, st.angular_velocity.x = 10.0, -1.0, 0.75, 0.01
    cmd = DroneCommand(drone_id=4, step=99, collective_thrust=350.0, spray=True, hold=False)
    cmd.thrust_world.z, cmd.moment_body.y, cmd.attitude_setpoint.x = 351.0, -2.5, 0.05
    field = Field(
        boundary=Polygon(points=[Point32(x=0.0, y=0.0), Point32(x=150.0, y=0.0), Point32(x=150.0, y=90.0)]),
        obstacles=[Obstacle(name="tree", radius_m=3.0, keepout_radius_m=4.0)],
        no_spray_zones=[Polygon(points=[Point32(x=1.0, y=1.0), Point32(x=2.0, y=1.0), Point32(x=2.0, y=2.0)])],
        origin_lat_deg=52.5, origin_lon_deg=13.25, origin_alt_m=34.0,
    )
    field.obstacles[0].center.x, field.obstacles[0].center.y = 20.0, 3.0
    status = MissionStatus(drone_id=1, phase=MissionStatus.PHASE_TURN, progress_pct=37.5, detail="turn 2")
    info = PlanInfo(plan_id=42, method="apf", planning_time_s=0.0125, path_length_m=612.5,
                    duration_s=220.0, reached=True, message="")
    return {
        "Trajectory": traj, "DroneState": st, "DroneCommand": cmd, "Field": field,
        "MissionStatus": status, "PlanInfo": info,
        "FleetState": FleetState(step=1234, drones=[st, st]),
        "FleetCommand": FleetCommand(step=99, commands=[cmd]),
    }


def same(a: Any, b: Any) -> bool:
    """Field-by-field equality of two ROS messages (floats exact, as DDS preserves them)."""
    if hasattr(a, "get_fields_and_field_types"):
        return all(same(getattr(a, f), getattr(b, f)) for f in a.get_fields_and_field_types())
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    return bool(a == b)


QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def send() -> int:
    rclpy.init()
    node = rclpy.create_node("smoke_sender")
    msgs = make_messages()
    pubs = {name: node.create_publisher(type(m), f"/smoke/{name}", QOS) for name, m in msgs.items()}
    try:
        while rclpy.ok():
            for name, m in msgs.items():
                pubs[name].publish(m)
            rclpy.spin_once(node, timeout_sec=0.2)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def receive(timeout_s: float = 30.0) -> int:
    rclpy.init()
    node = rclpy.create_node("smoke_receiver")
    expected = make_messages()
    got: dict[str, Any] = {}

    def cb_for(name: str) -> Any:
        return lambda m: got.setdefault(name, m)

    subs = [node.create_subscription(type(m), f"/smoke/{n}", cb_for(n), QOS) for n, m in expected.items()]
    deadline = time.monotonic() + timeout_s
    while len(got) < len(expected) and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    rc = 0
    for name, m in expected.items():
        if name not in got:
            print(f"TIMEOUT {name}", flush=True)
            rc = 3
        elif not same(m, got[name]):
            print(f"MISMATCH {name}: {got[name]}", flush=True)
            rc = rc or 1
        else:
            print(f"OK {name}", flush=True)
    del subs
    node.destroy_node()
    rclpy.try_shutdown()
    return rc


if __name__ == "__main__":
    sys.exit(send() if sys.argv[1:] == ["send"] else receive())

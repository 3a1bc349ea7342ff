"""Conversions between agri_msgs messages and the core value types.

This module imports message types (agri_msgs, geometry_msgs, builtin_interfaces)
but never rclpy, so nodes, recorders and analysis tools share one conversion.
Frames are unchanged: messages and cores are both ENU world / FLU body.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point, Point32, PoseStamped, Vector3
from geometry_msgs.msg import Polygon as PolygonMsg
from nav_msgs.msg import Path
from shapely.geometry import Polygon

from agri_common.field import Field, GeoOrigin, Obstacle
from agri_common.fleet_clock import FleetClock
from agri_common.trajectory import Trajectory
from agri_common.types import ControlCommand, DroneStateCore, FloatArray
from agri_msgs.msg import DroneCommand, DroneState, FleetHold, TrajectoryPoint
from agri_msgs.msg import Field as FieldMsg
from agri_msgs.msg import Obstacle as ObstacleMsg
from agri_msgs.msg import Trajectory as TrajectoryMsg

NS_PER_S = 1_000_000_000
PATH_STRIDE = 10
"""nav_msgs/Path keeps every PATH_STRIDE-th trajectory sample (0.1 s at 100 Hz) and the last."""


def seconds_to_duration(t_s: float) -> Duration:
    """Seconds to builtin_interfaces/Duration."""
    ns = round(t_s * NS_PER_S)
    return Duration(sec=ns // NS_PER_S, nanosec=ns % NS_PER_S)


def duration_to_seconds(d: Any) -> float:
    """builtin_interfaces/Duration (or Time) to seconds."""
    return float(d.sec) + float(d.nanosec) * 1e-9


def seconds_to_time(t_s: float) -> Time:
    """Seconds to builtin_interfaces/Time."""
    ns = round(t_s * NS_PER_S)
    return Time(sec=ns // NS_PER_S, nanosec=ns % NS_PER_S)


def time_to_ns(t: Any) -> int:
    """builtin_interfaces/Time to integer nanoseconds."""
    return int(t.sec) * NS_PER_S + int(t.nanosec)


def vec3(v: FloatArray) -> Vector3:
    """(3,) array to geometry_msgs/Vector3."""
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def point(v: FloatArray) -> Point:
    """(3,) array to geometry_msgs/Point."""
    return Point(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def xyz(m: Any) -> FloatArray:
    """geometry_msgs Point/Vector3 to a (3,) array."""
    return np.array([m.x, m.y, m.z], dtype=np.float64)


def trajectory_to_msg(traj: Trajectory, stamp: Time | None = None, frame_id: str = "map") -> TrajectoryMsg:
    """Core trajectory to agri_msgs/Trajectory."""
    msg = TrajectoryMsg()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    msg.drone_id = int(traj.drone_id)
    msg.plan_id = int(traj.plan_id)
    pts = []
    t, p = traj.t_s.tolist(), traj.position_m.tolist()
    v, a = traj.velocity_mps.tolist(), traj.acceleration_mps2.tolist()
    yaw, yr = traj.yaw_rad.tolist(), traj.yaw_rate_radps.tolist()
    spray, phase = traj.spray.tolist(), traj.phase.tolist()
    # Filling the default sub-messages in place is about twice as fast as building
    # new Point/Vector3/Duration objects (the generated setters type-check each one).
    for i in range(traj.n):
        ns = round(t[i] * NS_PER_S)
        pt = TrajectoryPoint()
        tfs = pt.time_from_start
        tfs.sec, tfs.nanosec = ns // NS_PER_S, ns % NS_PER_S
        pp, pv, pa = pt.position, pt.velocity, pt.acceleration
        pp.x, pp.y, pp.z = p[i]
        pv.x, pv.y, pv.z = v[i]
        pa.x, pa.y, pa.z = a[i]
        pt.yaw = yaw[i]
        pt.yaw_rate = yr[i]
        pt.spray = spray[i]
        pt.phase = phase[i]
        pts.append(pt)
    msg.points = pts
    return msg


def trajectory_from_msg(msg: Any) -> Trajectory:
    """agri_msgs/Trajectory to a core trajectory (raises TrajectoryError when malformed)."""
    pts = msg.points
    n = len(pts)
    t = np.empty(n)
    pva = np.empty((n, 9))
    yaw = np.empty((n, 2))
    spray = np.empty(n, dtype=np.bool_)
    phase = np.empty(n, dtype=np.uint8)
    for i, pt in enumerate(pts):
        t[i] = pt.time_from_start.sec + pt.time_from_start.nanosec * 1e-9
        p, v, a = pt.position, pt.velocity, pt.acceleration
        pva[i] = (p.x, p.y, p.z, v.x, v.y, v.z, a.x, a.y, a.z)
        yaw[i] = (pt.yaw, pt.yaw_rate)
        spray[i] = pt.spray
        phase[i] = pt.phase
    return Trajectory(
        t_s=t, position_m=pva[:, 0:3], velocity_mps=pva[:, 3:6], acceleration_mps2=pva[:, 6:9],
        yaw_rad=yaw[:, 0], yaw_rate_radps=yaw[:, 1], spray=spray, phase=phase,
        drone_id=int(msg.drone_id), plan_id=int(msg.plan_id),
    )


def state_from_msg(msg: Any) -> DroneStateCore:
    """agri_msgs/DroneState to the core state."""
    return DroneStateCore(
        position_m=xyz(msg.position), velocity_mps=xyz(msg.velocity),
        attitude_rad=xyz(msg.attitude), body_rate_radps=xyz(msg.angular_velocity),
        mass_kg=float(msg.mass_kg), tank_l=float(msg.tank_l), spraying=bool(msg.spraying),
        landed=bool(msg.landed), holding=bool(msg.holding),
    )


def state_to_msg(state: DroneStateCore, drone_id: int, step: int = 0, msg: Any = None) -> DroneState:
    """Core state to agri_msgs/DroneState (fills ``msg`` in place when given)."""
    out = DroneState() if msg is None else msg
    out.drone_id = int(drone_id)
    out.step = int(step)
    out.position = point(state.position_m)
    out.velocity = vec3(state.velocity_mps)
    out.attitude = vec3(state.attitude_rad)
    out.angular_velocity = vec3(state.body_rate_radps)
    out.mass_kg = float(state.mass_kg)
    out.tank_l = float(state.tank_l)
    out.spraying = bool(state.spraying)
    out.landed = bool(state.landed)
    out.holding = bool(state.holding)
    return out


def command_to_msg(cmd: ControlCommand, drone_id: int, step: int = 0) -> DroneCommand:
    """Core command to agri_msgs/DroneCommand."""
    out = DroneCommand()
    out.drone_id = int(drone_id)
    out.step = int(step)
    out.thrust_world = vec3(cmd.thrust_world_n)
    out.collective_thrust = float(cmd.collective_thrust_n)
    out.moment_body = vec3(cmd.moment_body_nm)
    out.attitude_setpoint = vec3(cmd.attitude_setpoint_rad)
    out.spray = bool(cmd.spray)
    out.hold = bool(cmd.hold)
    return out


def command_from_msg(msg: Any) -> ControlCommand:
    """agri_msgs/DroneCommand to the core command."""
    return ControlCommand(
        thrust_world_n=xyz(msg.thrust_world), collective_thrust_n=float(msg.collective_thrust),
        moment_body_nm=xyz(msg.moment_body), attitude_setpoint_rad=xyz(msg.attitude_setpoint),
        spray=bool(msg.spray), hold=bool(msg.hold),
    )


def _polygon_msg(poly: Polygon) -> PolygonMsg:
    coords = list(poly.exterior.coords)[:-1]
    return PolygonMsg(points=[Point32(x=float(x), y=float(y), z=0.0) for x, y in coords])


def field_to_msg(field: Field, frame_id: str = "map") -> FieldMsg:
    """Core field to agri_msgs/Field."""
    msg = FieldMsg()
    msg.header.frame_id = frame_id
    msg.boundary = _polygon_msg(field.boundary)
    msg.obstacles = [
        ObstacleMsg(
            name=ob.name, center=Point(x=ob.center_m[0], y=ob.center_m[1], z=0.0),
            radius_m=ob.radius_m, keepout_radius_m=field.keepout_radius_m(ob),
        )
        for ob in field.obstacles
    ]
    msg.no_spray_zones = [_polygon_msg(z) for z in field.no_spray_zones]
    o = field.origin
    msg.origin_lat_deg = o.lat_deg if o else math.nan
    msg.origin_lon_deg = o.lon_deg if o else math.nan
    msg.origin_alt_m = o.alt_m if o else math.nan
    return msg


def field_from_msg(msg: Any, source: str = "agri_msgs/Field") -> Field:
    """agri_msgs/Field to the core field (keep-out margin from the first obstacle)."""
    obstacles = tuple(Obstacle(o.name, (o.center.x, o.center.y), o.radius_m) for o in msg.obstacles)
    margin = float(msg.obstacles[0].keepout_radius_m - msg.obstacles[0].radius_m) if msg.obstacles else 0.0
    origin = None
    if math.isfinite(msg.origin_lat_deg) and math.isfinite(msg.origin_lon_deg):
        origin = GeoOrigin(msg.origin_lat_deg, msg.origin_lon_deg, msg.origin_alt_m)
    return Field(
        boundary=Polygon([(p.x, p.y) for p in msg.boundary.points]), obstacles=obstacles,
        no_spray_zones=tuple(Polygon([(p.x, p.y) for p in z.points]) for z in msg.no_spray_zones),
        keepout_margin_m=max(margin, 0.0), origin=origin, source=source,
    )


def path_msg(traj: Trajectory, frame_id: str = "map", stride: int = PATH_STRIDE) -> Path:
    """nav_msgs/Path for viewers: every ``stride``-th sample and the last, yaw as a quaternion about z."""
    msg = Path()
    msg.header.frame_id = frame_id
    idx = list(range(0, traj.n, stride))
    if idx[-1] != traj.n - 1:
        idx.append(traj.n - 1)
    pos, yaw = traj.position_m.tolist(), traj.yaw_rad.tolist()
    poses = []
    for i in idx:
        ps = PoseStamped()
        ps.header.frame_id = frame_id
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = pos[i]
        ps.pose.orientation.z = math.sin(0.5 * yaw[i])
        ps.pose.orientation.w = math.cos(0.5 * yaw[i])
        poses.append(ps)
    msg.poses = poses
    return msg


def fleet_hold_to_msg(clock: FleetClock, stamp: Time | None = None) -> FleetHold:
    """agri_msgs/FleetHold of a hold history whose instants are seconds of the stamp's time base."""
    msg = FleetHold()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.instants = [seconds_to_time(t) for t in clock.instants_s]
    msg.holds = list(clock.holds)
    msg.rewinds_s = [float(r) for r in clock.rewinds_s]
    msg.ramp_s = float(clock.ramp_s)
    msg.reason = clock.reason
    return msg


def fleet_hold_from_msg(msg: Any, offset_s: float = 0.0) -> FleetClock:
    """The hold history of an agri_msgs/FleetHold, every instant plus ``offset_s`` (to convert the
    stamps' time base into the consumer's clock). Raises FleetClockError on a malformed history."""
    return FleetClock(tuple(time_to_ns(t) * 1e-9 + offset_s for t in msg.instants),
                      tuple(bool(h) for h in msg.holds), float(msg.ramp_s), str(msg.reason),
                      tuple(float(r) for r in msg.rewinds_s))

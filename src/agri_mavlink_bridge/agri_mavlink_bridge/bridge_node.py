"""bridge_node: one drone's MAVLink bridge under /drone_<i> (thin ROS wrapper of :class:`Bridge`).

Publishes ``state`` (agri_msgs/DroneState, ENU/FLU) on every LOCAL_POSITION_NED
(ATTITUDE before the EKF has a position) and at 2 Hz while the link is down, and
``reference_start`` (builtin_interfaces/Time, transient local: this node's clock
time of the streamed reference's t = 0, once known; the controller's
``start_from_vehicle`` runs its reference clock from it); subscribes
``command`` and ``reference``; serves ``arm``, ``disarm``, ``land``,
``return`` (agri_msgs/Trigger), ``set_mode`` (SetMode) and ``takeoff`` (Takeoff).
``flight_health`` (agri_msgs/FlightHealth, 2 Hz and on change: streaming the reference, link,
how far behind its reference a held drone stopped) feeds mission_node's fleet hold;
``/fleet/hold`` (agri_msgs/FleetHold) stops, rewinds and restarts the streamed reference with
the fleet's.
The signing key is read from ``key_file``; only the path is a parameter.
"""

from __future__ import annotations

import logging
import math
import sys
import time
from pathlib import Path
from typing import Any

import rclpy
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import ParameterDescriptor, ParameterType, SetParametersResult
from rclpy._rclpy_pybind11 import RCLError
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool

from agri_common.errors import AgriError, TrajectoryError
from agri_common.field import Field, GeoOrigin, load_field
from agri_common.fleet_clock import FleetClockError
from agri_common.msg_convert import (
    command_from_msg,
    fleet_hold_from_msg,
    state_to_msg,
    time_to_ns,
    trajectory_from_msg,
)
from agri_mavlink_bridge.bridge import Bridge
from agri_mavlink_bridge.bridge_params import LIVE, NODE_ONLY, PARAMETER_DESCRIPTIONS
from agri_mavlink_bridge.config import BridgeConfig
from agri_mavlink_bridge.errors import BridgeConfigError, FenceError, SigningKeyError
from agri_mavlink_bridge.fence import fence_for
from agri_mavlink_bridge.signing import key_file_is_private, load_key
from agri_mavlink_bridge.waker import ReadableWaker
from agri_msgs.msg import DroneCommand, DroneState, FleetHold, FlightHealth
from agri_msgs.msg import Trajectory as TrajectoryMsg
from agri_msgs.srv import SetMode, Takeoff, Trigger

POLL_PERIOD_S = 0.1
"""Fallback poll of the link (reopen with backoff); bytes that arrive wake the executor at once
through :class:`agri_mavlink_bridge.waker.ReadableWaker`. Measured on one idle bridge linked to a
simulated ArduCopter (load 1.7): 20 % of a core, against 55 % when a 500 Hz timer polled the link."""
FAST_POLL_PERIOD_S = 0.002
"""Poll period for a link without a file descriptor (the waker cannot watch it)."""
FLIGHT_OK_PERIOD_S = 0.5
"""``flight_health`` is re-sent this often (and on every change of ``flying``): mission_node takes 1.5 s of
silence as a dead bridge."""
STATE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
REFERENCE_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
class BridgeNode(Node):
    """ROS side of one bridge (see the module doc)."""

    def __init__(self) -> None:
        super().__init__("bridge")
        defaults = BridgeConfig()
        values: dict[str, Any] = {"drone_id": 0, "fence_field_file": ""}
        for name in PARAMETER_DESCRIPTIONS:
            if name in NODE_ONLY:
                continue
            value = getattr(defaults, name)
            values[name] = value.value if hasattr(value, "value") else value
        for name, value in values.items():
            self.declare_parameter(name, value, ParameterDescriptor(
                description=PARAMETER_DESCRIPTIONS[name], type=_param_type(value), read_only=False))
        self.drone_id = int(self.get_parameter("drone_id").value)
        self.config = self._config_from({n: self.get_parameter(n).value for n in values})
        self.fence_field, self.fence_origin = _fence_field(str(self.get_parameter("fence_field_file").value),
                                                           self.config.field_origin)
        key = load_key(self.config.key_file) if self.config.key_file else None
        if key is not None and not key_file_is_private(key.path):
            self.get_logger().warning(f"signing key file {key.path} is readable by group/others")
        self.bridge = Bridge(self.config, key)
        self.bridge.on_telemetry = self._on_telemetry
        self.bridge.after_tick = self._after_tick
        self.add_on_set_parameters_callback(self._on_set)
        self.pub = self.create_publisher(DroneState, "state", STATE_QOS)
        self._start_pub = self.create_publisher(Time, "reference_start", REFERENCE_QOS)
        self._start_sent: float | None = None
        self._ready_pub = self.create_publisher(Bool, "ready", REFERENCE_QOS)
        self._ready_sent: bool | None = None
        if self.config.wait_for_fleet_start:
            self.create_subscription(Time, "/fleet/start", self._on_fleet_start, REFERENCE_QOS)
        self.create_subscription(DroneCommand, "command", self._on_command, STATE_QOS)
        self.create_subscription(TrajectoryMsg, "reference", self._on_reference, REFERENCE_QOS)
        self._ok_pub = self.create_publisher(FlightHealth, "flight_health", STATE_QOS)
        self._ok_sent: tuple[bool, float] = (False, -1.0)
        self.create_subscription(FleetHold, "/fleet/hold", self._on_fleet_hold, REFERENCE_QOS)
        self.create_service(Trigger, "arm", lambda rq, rs: self._reply(rs, self.bridge.arm()))
        self.create_service(Trigger, "disarm", lambda rq, rs: self._reply(rs, self.bridge.disarm()))
        self.create_service(Trigger, "land", lambda rq, rs: self._reply(rs, self.bridge.land()))
        self.create_service(Trigger, "return", lambda rq, rs: self._reply(rs, self.bridge.return_to_launch()))
        self.create_service(SetMode, "set_mode", lambda rq, rs: self._reply(rs, self.bridge.set_mode(rq.mode)))
        self.create_service(Takeoff, "takeoff", lambda rq, rs: self._reply(rs, self.bridge.takeoff(rq.altitude_m)))
        self._last_pub_s = 0.0
        self._fast_poll: Any = None
        self.create_timer(POLL_PERIOD_S, self._poll)
        self._readable = self.create_guard_condition(self._on_readable)
        self.waker = ReadableWaker(self.bridge.link.fileno, self._readable.trigger).start()
        self._tick_timer = self.create_timer(self.config.setpoint_period_s, self._tick)
        log = self.get_logger()
        log.info(f"bridge for drone {self.drone_id}: {self.config.connection_url} -> system "
                 f"{self.config.target_system}, {self.config.autopilot.value}, {self.config.setpoint_mode.value} "
                 f"setpoints at {self.config.setpoint_rate_hz:g} Hz, signing {'on' if key else 'off'}")

    @staticmethod
    def _config_from(values: dict[str, Any]) -> BridgeConfig:
        kwargs = {k: v for k, v in values.items() if k not in NODE_ONLY}
        return BridgeConfig(**kwargs, require_fence=bool(values.get("fence_field_file")))

    def _on_set(self, params: list[Any]) -> SetParametersResult:
        changes = {p.name: p.value for p in params}
        fixed = sorted(set(changes) - set(LIVE))
        if fixed:
            return SetParametersResult(successful=False, reason=f"{', '.join(fixed)}: fixed at start, restart the node")
        merged = {**{n: self.get_parameter(n).value for n in PARAMETER_DESCRIPTIONS}, **changes}
        try:
            config = self._config_from(merged)
        except (BridgeConfigError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.config = config
        self.bridge.config = config
        self.bridge.link.config = config
        self._tick_timer.cancel()
        self._tick_timer = self.create_timer(config.setpoint_period_s, self._tick)
        return SetParametersResult(successful=True)

    def _on_command(self, msg: Any) -> None:
        try:
            self.bridge.on_command(command_from_msg(msg))
        except ValueError as exc:
            self.get_logger().warning(f"ignoring malformed command: {exc}")

    def _on_reference(self, msg: Any) -> None:
        try:
            traj = trajectory_from_msg(msg)
        except TrajectoryError as exc:
            self.get_logger().error(f"ignoring reference: {exc}")
            return
        stamp_ns = time_to_ns(msg.header.stamp)
        start = None
        if stamp_ns:
            age_s = (self.get_clock().now().nanoseconds - stamp_ns) * 1e-9
            start = time.monotonic() - age_s
        self.bridge.on_reference(traj, start)
        self.get_logger().info(f"reference: {traj.n} samples, {traj.duration_s:.1f} s")
        if self.fence_field is not None and self.fence_origin is not None:
            try:
                fence = fence_for(self.fence_field, self.fence_origin, traj.position_m,
                                  source=f"drone {self.drone_id}'s reference")
            except FenceError as exc:
                self.get_logger().error(f"no fence for this reference, so nothing is flown: {exc}")
                self.bridge.set_fence(None)
                return
            self.bridge.set_fence(fence.items)
            self.get_logger().info(f"fence for the reference: {len(fence.inclusion_enu_m)}-vertex inclusion polygon, "
                                   f"{len(fence.exclusions)} exclusion circle(s); uploading")

    def _on_telemetry(self, kind: str) -> None:
        have_pos = self.bridge.snapshot().have_position
        if kind == "LOCAL_POSITION_NED" or (kind == "ATTITUDE" and not have_pos):
            self._publish()

    def _publish(self) -> None:
        b = self.bridge
        if not b.telemetry.frame.known:
            return  # not placed on the field yet: its positions are in its own EKF frame, none is reported
        snap = b.snapshot()
        msg = state_to_msg(b.state(), self.drone_id)
        now = self.get_clock().now()
        # the latest position's own time, also while it is stale (link lost: forgotten, not renewed)
        age_s = time.monotonic() - b.position_sample_time_s() if math.isfinite(snap.position_time_s) else 0.0
        # stamped when the vehicle measured it (TIMESYNC offset), not when this loop got to it; a position
        # repeated while the telemetry is lost keeps its old stamp (it is not a new measurement)
        msg.header.stamp = (now - Duration(nanoseconds=round(age_s * 1e9)) if age_s > 0.0 else now).to_msg()
        msg.header.frame_id = "map"
        msg.armed = snap.armed
        msg.mode = snap.mode
        msg.link_ok = b.link_ok
        msg.healthy = snap.healthy and b.link_ok
        self.pub.publish(msg)
        self._last_pub_s = time.monotonic()

    def _poll(self) -> None:
        try:
            self.bridge.poll()
        except (AgriError, OSError, ValueError) as exc:  # never let one bad read stop the node
            self.get_logger().error(f"MAVLink poll failed: {exc}")
        link = self.bridge.link
        if self._fast_poll is None and link.is_open and link.fileno() is None:
            self.get_logger().warning(f"the link has no file descriptor to wait on: polling it every "
                                      f"{FAST_POLL_PERIOD_S * 1e3:g} ms")
            self._fast_poll = self.create_timer(FAST_POLL_PERIOD_S, self._poll)

    def _on_readable(self) -> None:
        self._poll()
        self.waker.consumed()

    def _tick(self) -> None:
        try:
            d = self.bridge.tick()
        except (AgriError, OSError, ValueError) as exc:
            self.get_logger().error(f"setpoint tick failed: {exc}")
            return
        self._after_tick(d)

    def _after_tick(self, d: Any) -> None:
        """The outputs of one tick (also from inside a service's wait for its ACK)."""
        if d.link_lost or d.link_restored or time.monotonic() - self._last_pub_s > 0.5:
            self._publish()
        self._publish_reference_start()
        if self.config.wait_for_fleet_start:
            self._publish_ready()
        ok, now = self.bridge.flight_ok, time.monotonic()
        if ok != self._ok_sent[0] or now - self._ok_sent[1] >= FLIGHT_OK_PERIOD_S:
            self._ok_sent = (ok, now)
            health = FlightHealth(drone_id=self.drone_id, flying=ok, link_ok=self.bridge.telemetry_fresh,
                                  rejoin_lag_s=self.bridge.rejoin_lag_s())
            health.header.stamp = self.get_clock().now().to_msg()
            self._ok_pub.publish(health)

    def _on_fleet_hold(self, msg: Any) -> None:
        offset_s = time.monotonic() - self.get_clock().now().nanoseconds * 1e-9
        try:
            clock = fleet_hold_from_msg(msg, offset_s)
        except FleetClockError as exc:
            self.get_logger().error(f"ignoring /fleet/hold: {exc}")
            return
        self.bridge.on_fleet_hold(clock)
        what = "fleet resumes" if not clock.holding else (
            "fleet rewinds its reference" if clock.rewound else f"fleet hold: {clock.reason}")
        self.get_logger().warning(what)

    def _on_fleet_start(self, msg: Time) -> None:
        age_s = (self.get_clock().now().nanoseconds - time_to_ns(msg)) * 1e-9
        self.bridge.on_fleet_start(time.monotonic() - age_s)
        self.get_logger().info(f"fleet start in {-age_s:.2f} s")

    def _publish_ready(self) -> None:
        ready = self.bridge.ready_for_fleet_start
        if ready != self._ready_sent:
            self._ready_sent = ready
            self._ready_pub.publish(Bool(data=ready))

    def _publish_reference_start(self) -> None:
        """``reference_start`` (latched): this node's clock time of the reference's t = 0, when it changes,
        so that the controller's reference clock (status, spray) runs with the setpoints streamed here."""
        start = self.bridge.reference_start_s
        if start is None or start == self._start_sent:
            return
        self._start_sent = start
        ns = self.get_clock().now().nanoseconds - round((time.monotonic() - start) * 1e9)
        self._start_pub.publish(Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000))
        self.get_logger().info(f"reference clock started ({time.monotonic() - start:.2f} s ago)")

    @staticmethod
    def _reply(response: Any, result: Any) -> Any:
        response.success = bool(result.success)
        response.message = str(result.message)
        return response

    def destroy_node(self) -> None:
        """Spray off and close the link before the node goes (a node whose configuration was refused in its
        constructor has neither: rclpy's shutdown still destroys it)."""
        waker, bridge = getattr(self, "waker", None), getattr(self, "bridge", None)
        if waker is not None:
            waker.stop()
        if bridge is not None:
            bridge.close()
        super().destroy_node()


def _fence_field(path: str, field_origin: GeoOrigin | None) -> tuple[Field | None, GeoOrigin | None]:
    """The fence's field and its WGS84 origin (the field's own, else ``field_origin``); (None, None) without one."""
    if not path:
        return None, None
    try:
        fld = load_field(Path(path))
    except (OSError, ValueError) as exc:
        raise BridgeConfigError(f"fence_field_file {path}: {exc}") from exc
    origin = fld.origin if fld.origin is not None else field_origin
    if origin is None:
        raise BridgeConfigError(f"fence_field_file {path} has no WGS84 origin and field_origin_* are not set: "
                                "a fence is in WGS84")
    return fld, origin


def _param_type(value: object) -> int:
    if isinstance(value, bool):
        return int(ParameterType.PARAMETER_BOOL)
    if isinstance(value, int):
        return int(ParameterType.PARAMETER_INTEGER)
    if isinstance(value, float):
        return int(ParameterType.PARAMETER_DOUBLE)
    return int(ParameterType.PARAMETER_STRING)


class _RosLogHandler(logging.Handler):
    """Forwards the core's logging records to the node's rclpy logger."""

    def __init__(self, node: Node) -> None:
        super().__init__()
        self.node = node

    def emit(self, record: logging.LogRecord) -> None:
        log = self.node.get_logger()
        text = record.getMessage()
        if record.levelno >= logging.ERROR:
            log.error(text)
        elif record.levelno >= logging.WARNING:
            log.warning(text)
        else:
            log.info(text)


def main(args: list[str] | None = None) -> None:
    """Entry point ``bridge_node``."""
    rclpy.init(args=args)
    node: BridgeNode | None = None
    try:
        node = BridgeNode()
        core_log = logging.getLogger("agri_mavlink_bridge")
        core_log.addHandler(_RosLogHandler(node))
        core_log.setLevel(logging.INFO)
        core_log.propagate = False
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except (BridgeConfigError, SigningKeyError) as exc:
        print(f"bridge_node: {exc}", file=sys.stderr)
        sys.exit(2)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        if rclpy.ok():
            raise  # a real failure; otherwise SIGINT shut the context down under the executor: a normal stop
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()

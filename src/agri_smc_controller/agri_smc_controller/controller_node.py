"""controller_node: the SMC (or PID) controller of one drone, under namespace /drone_<i>.

Subscribes ``reference`` (agri_msgs/Trajectory, transient local) and the state
(``state`` as agri_msgs/DroneState, or ``/fleet/state`` as FleetState picking
``drone_id``, by the ``state_topic`` parameter), and with ``start_from_vehicle``
``reference_start`` (builtin_interfaces/Time, transient local: the MAVLink bridge's
time of the reference's t = 0) and ``/fleet/hold`` (agri_msgs/FleetHold: the reference
clock stops and goes on with the fleet's); publishes ``command`` and ``mission_status``.
All the logic is :class:`ControllerRuntime` (shared with controller_container);
this module converts messages and wires parameters.

Also home of :class:`ControllerParameters`, the parameter binding that
controller_container reuses.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import rclpy
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from agri_common.cdr import decode_reference
from agri_common.errors import AgriError
from agri_common.fleet_clock import FleetClockError
from agri_common.msg_convert import command_to_msg, duration_to_seconds, fleet_hold_from_msg, state_from_msg
from agri_msgs.msg import DroneCommand, DroneState, FleetHold, FleetState, MissionStatus
from agri_msgs.msg import Trajectory as TrajectoryMsg
from agri_smc_controller.params import PARAMETERS, ControllerSettings, ParamValue, build_settings
from agri_smc_controller.runtime import ControllerRuntime

RELIABLE_10 = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                         history=HistoryPolicy.KEEP_LAST)
LATCHED_1 = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                       history=HistoryPolicy.KEEP_LAST)


class ControllerParameters:
    """Declares the controller parameters on ``node``, validates every set, rebuilds settings.

    ``on_change(settings)`` runs after an accepted change.
    """

    def __init__(self, node: Node, on_change: Callable[[ControllerSettings], None] | None = None) -> None:
        self._node = node
        self._on_change = on_change
        for spec in PARAMETERS:
            node.declare_parameter(spec.name, spec.default, ParameterDescriptor(description=spec.description))
        self._values: dict[str, ParamValue] = {s.name: node.get_parameter(s.name).value for s in PARAMETERS}
        self.settings = build_settings(self._values)  # raises ControllerConfigError on bad launch values
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._apply)

    def _candidate(self, params: Sequence[Parameter]) -> dict[str, ParamValue]:
        values = dict(self._values)
        for p in params:
            if p.name in values:
                values[p.name] = p.value
        return values

    def _validate(self, params: list[Parameter]) -> SetParametersResult:
        try:
            build_settings(self._candidate(params))
        except (AgriError, ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply(self, params: list[Parameter]) -> None:
        self._values = self._candidate(params)
        self.settings = build_settings(self._values)
        if self._on_change is not None:
            self._on_change(self.settings)


def status_msg(runtime: ControllerRuntime, stamp: Any) -> MissionStatus:
    """The runtime's mission status as a message."""
    report = runtime.status()
    msg = MissionStatus()
    msg.header.stamp = stamp
    msg.header.frame_id = "map"
    msg.drone_id = runtime.drone_id
    msg.phase = int(report.phase)
    msg.progress_pct = float(report.progress_pct)
    msg.detail = report.detail
    return msg


class ControllerNode(Node):
    """One drone's controller (see the module doc)."""

    def __init__(self) -> None:
        super().__init__("controller")
        self.declare_parameter("drone_id", 0, ParameterDescriptor(description="0-based drone index", read_only=True))
        self.declare_parameter("state_topic", "state", ParameterDescriptor(
            description="'state' (DroneState, this namespace) or '/fleet/state' (FleetState, picks drone_id)",
            read_only=True))
        self.drone_id = int(self.get_parameter("drone_id").value)
        if self.drone_id < 0:
            raise ValueError(f"parameter drone_id={self.drone_id} must be >= 0")
        self.params = ControllerParameters(self, self._settings_changed)
        settings = self.params.settings
        self.runtime = ControllerRuntime(self.drone_id, settings.make_controller(), settings.runtime)
        self._pending: tuple[int, float, Any, Any] | None = None
        self._last_step = 0
        self._cmd_pub = self.create_publisher(DroneCommand, "command", RELIABLE_10)
        self._status_pub = self.create_publisher(MissionStatus, "mission_status", RELIABLE_10)
        self.create_subscription(TrajectoryMsg, "reference", self._on_reference, LATCHED_1, raw=True)
        if settings.runtime.start_from_vehicle:
            self.create_subscription(Time, "reference_start", self._on_reference_start, LATCHED_1)
            self.create_subscription(FleetHold, "/fleet/hold", self._on_fleet_hold, LATCHED_1)
        topic = str(self.get_parameter("state_topic").value)
        if topic.rstrip("/").endswith("fleet/state"):
            self.create_subscription(FleetState, topic, self._on_fleet_state, RELIABLE_10)
        else:
            self.create_subscription(DroneState, topic, self._on_state, RELIABLE_10)
        self._rt_timer = None
        if not settings.runtime.lockstep:
            self._rt_timer = self.create_timer(1.0 / settings.smc.control_rate_hz, self._on_timer)
        self.create_timer(1.0 / settings.status_rate_hz, self._publish_status)
        self._stale_logged = False
        self.get_logger().info(
            f"drone {self.drone_id}: method={settings.method.value} lockstep={settings.runtime.lockstep} "
            f"state_topic={topic}")

    def _settings_changed(self, settings: ControllerSettings) -> None:
        self.runtime.replace_controller(settings.make_controller())
        self.get_logger().info(f"controller parameters changed: method={settings.method.value}")

    def _on_reference(self, data: bytes) -> None:
        try:
            traj, stamp_s = decode_reference(data)  # raw: one numpy view, not 30k point objects
        except (AgriError, ValueError) as exc:
            self.get_logger().error(f"reference rejected: {exc}")
            return
        self.runtime.set_reference(traj, stamp_s)
        self.get_logger().info(f"reference: {traj.n} points, {traj.duration_s:.1f} s, plan {traj.plan_id}")
        if self._pending is not None and self.params.settings.runtime.lockstep:
            self._answer(*self._pending)

    def _on_reference_start(self, msg: Time) -> None:
        start_s = duration_to_seconds(msg)
        self.runtime.set_start(start_s)
        self.get_logger().info(f"reference clock: t = 0 at {start_s:.3f} s (from the vehicle side)")

    def _on_fleet_hold(self, msg: FleetHold) -> None:
        try:
            clock = fleet_hold_from_msg(msg)  # stamped on the clock the states are stamped with
        except FleetClockError as exc:
            self.get_logger().error(f"ignoring /fleet/hold: {exc}")
            return
        self.runtime.set_fleet_clock(clock)
        self.get_logger().warning(f"fleet hold: {clock.reason}" if clock.holding else "fleet resumes")

    def _on_fleet_state(self, msg: FleetState) -> None:
        for st in msg.drones:
            if int(st.drone_id) == self.drone_id:
                self._on_state(st)
                return

    def _on_state(self, msg: DroneState) -> None:
        t_s = duration_to_seconds(msg.header.stamp)
        try:
            state = state_from_msg(msg)
        except (AgriError, ValueError) as exc:
            self.get_logger().error(f"state rejected: {exc}", throttle_duration_sec=5.0)
            return
        if self.params.settings.runtime.lockstep:
            self._answer(int(msg.step), t_s, state, msg.header.stamp)
        else:
            self.runtime.store_state(t_s, state, self.get_clock().now().nanoseconds * 1e-9)
            self._last_step = int(msg.step)

    def _answer(self, step: int, t_s: float, state: Any, stamp: Any = None) -> None:
        cmd = self.runtime.on_state(step, t_s, state)
        if cmd is None:
            self._pending = (step, t_s, state, stamp)
            return
        self._pending = None
        out = command_to_msg(cmd, self.drone_id, step)
        if stamp is not None:
            out.header.stamp = stamp
        out.header.frame_id = "map"
        self._cmd_pub.publish(out)

    def _on_timer(self) -> None:
        cmd = self.runtime.tick(self.get_clock().now().nanoseconds * 1e-9)
        if cmd is None:
            return
        if self.runtime.stale and not self._stale_logged:
            self.get_logger().warning(f"state older than {self.runtime.config.state_timeout_s} s: holding")
        self._stale_logged = self.runtime.stale
        out = command_to_msg(cmd, self.drone_id, self._last_step)
        out.header.stamp = self.get_clock().now().to_msg()
        out.header.frame_id = "map"
        self._cmd_pub.publish(out)

    def _publish_status(self) -> None:
        self._status_pub.publish(status_msg(self.runtime, self.get_clock().now().to_msg()))


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run agri_smc_controller controller_node``."""
    rclpy.init(args=args)
    node: ControllerNode | None = None
    try:
        node = ControllerNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (AgriError, ValueError) as exc:
        print(f"controller_node: {exc}", flush=True)
        raise SystemExit(2) from exc
    except RCLError:
        if rclpy.ok():
            raise  # a real failure; else SIGINT shut the context down under a timer's publish: a normal stop
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()

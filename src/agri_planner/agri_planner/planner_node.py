"""planner_node: plans the leader trajectory and publishes it (transient local).

Topics (reliable, transient local, depth 1, so a late subscriber still gets the plan):
``/fleet/leader_trajectory`` (agri_msgs/Trajectory, header stamp zero: the controller
starts it on receipt), ``/fleet/leader_path`` (nav_msgs/Path), ``/fleet/field``
(agri_msgs/Field), ``/fleet/field_markers`` (visualization_msgs/MarkerArray),
``/fleet/plan_info`` (agri_msgs/PlanInfo, the planning time).

Parameters: see :mod:`agri_planner.params`. A parameter change is validated on set
(an invalid value is rejected with the reason) and replans; ``plan_id`` increases per
plan. A bad field or a failed plan is logged, nothing is published (the last good
plan, if any, stays latched), the node keeps running, and a corrected parameter replans.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import rclpy
from nav_msgs.msg import Path as PathMsg
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from visualization_msgs.msg import MarkerArray

from agri_common.errors import AgriError
from agri_common.field import load_field
from agri_common.msg_convert import field_to_msg, trajectory_to_msg
from agri_msgs.msg import Field as FieldMsg
from agri_msgs.msg import PlanInfo
from agri_msgs.msg import Trajectory as TrajectoryMsg
from agri_planner.params import PARAMS, defaults, planner_config
from agri_planner.planner import plan_leader
from agri_planner.viz import field_markers, path_msg

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
CHECK_PERIOD_S = 0.05


def default_field_file() -> Path:
    """The installed paper simulation field."""
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("agri_planner")) / "config" / "paper_sim_field.yaml"


class PlannerNode(Node):
    """Thin ROS wrapper around :func:`agri_planner.planner.plan_leader`."""

    def __init__(self) -> None:
        super().__init__("planner")
        for spec in PARAMS:
            self.declare_parameter(spec.name, spec.default, ParameterDescriptor(description=spec.description))
        self.add_on_set_parameters_callback(self._on_set)
        self._pub_traj = self.create_publisher(TrajectoryMsg, "/fleet/leader_trajectory", LATCHED)
        self._pub_path = self.create_publisher(PathMsg, "/fleet/leader_path", LATCHED)
        self._pub_field = self.create_publisher(FieldMsg, "/fleet/field", LATCHED)
        self._pub_markers = self.create_publisher(MarkerArray, "/fleet/field_markers", LATCHED)
        self._pub_info = self.create_publisher(PlanInfo, "/fleet/plan_info", LATCHED)
        self._plan_id = 0
        self._dirty = True
        try:
            planner_config(self._values())
        except AgriError as exc:  # bad start-up values: log, stay silent until corrected
            self.get_logger().error(f"invalid parameters: {exc}")
            self._dirty = False
        self._timer = self.create_timer(CHECK_PERIOD_S, self._replan_if_needed)

    def _values(self, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
        vals = {name: self.get_parameter(name).value for name in defaults()}
        vals.update(overrides or {})
        return vals

    def _on_set(self, params: list[Any]) -> SetParametersResult:
        overrides = {p.name: p.value for p in params}
        try:
            planner_config(self._values(overrides))
        except (AgriError, TypeError, ValueError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self._dirty = True
        return SetParametersResult(successful=True)

    def _replan_if_needed(self) -> None:
        if not self._dirty:
            return
        self._dirty = False
        vals = self._values()
        field_file = Path(vals["field_file"]) if vals["field_file"] else default_field_file()
        frame_id = str(vals["frame_id"])
        try:
            cfg = planner_config(vals)
            fld = load_field(field_file)
            plan = plan_leader(fld, cfg, plan_id=self._plan_id + 1)
        except AgriError as exc:
            self.get_logger().error(f"no plan: {exc}")
            return
        self._plan_id += 1
        traj_msg = trajectory_to_msg(plan.trajectory, frame_id=frame_id)  # stamp zero: start on receipt
        field_msg = field_to_msg(fld, frame_id=frame_id)
        field_msg.header.stamp = self.get_clock().now().to_msg()
        info = PlanInfo(
            plan_id=self._plan_id, method=plan.method.value, planning_time_s=plan.planning_time_s,
            path_length_m=plan.path_length_m, duration_s=plan.trajectory.duration_s, reached=True, message="",
        )
        info.header.stamp = field_msg.header.stamp
        info.header.frame_id = frame_id
        self._pub_field.publish(field_msg)
        self._pub_markers.publish(field_markers(fld, frame_id))
        self._pub_path.publish(path_msg(plan.trajectory, frame_id))
        self._pub_traj.publish(traj_msg)
        self._pub_info.publish(info)
        self.get_logger().info(
            f"plan {self._plan_id}: {fld.name}, {plan.method.value}, {plan.route.n_passes} passes, "
            f"{plan.path_length_m:.1f} m, {plan.trajectory.duration_s:.1f} s, "
            f"{plan.keepout_entries} keep-out entries, planned in {plan.planning_time_s * 1e3:.1f} ms"
        )


def main(args: list[str] | None = None) -> None:
    """Entry point (ros2 run agri_planner planner_node)."""
    rclpy.init(args=args)
    node = None
    try:
        node = PlannerNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        if rclpy.ok():
            raise  # a real failure; else a signal shut the context down under the executor: a normal stop
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()

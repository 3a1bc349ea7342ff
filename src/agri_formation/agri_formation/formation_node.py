"""formation_node: fan the leader trajectory out into per-drone references.

Subscribes ``/fleet/leader_trajectory`` (agri_msgs/Trajectory) and, unless the
``field_file`` parameter names a field file, ``/fleet/field`` (agri_msgs/Field);
both reliable, transient local, depth 1. Publishes for every drone i
``/drone_<i>/reference`` (agri_msgs/Trajectory, the whole mission, same plan_id as
the leader, header.stamp zero) and ``/drone_<i>/path`` (nav_msgs/Path, every
``PATH_STRIDE``-th sample), both transient local, so late subscribers get the
latest plan. Every new leader trajectory is fanned out again. A plan that cannot
meet a constraint is refused: the reason is logged and nothing is published for it.
Parameters: :mod:`agri_formation.node_config` (checked on set; ``n_drones`` is
read-only). Changed parameters apply from the next leader trajectory on.
"""

from __future__ import annotations

import time
from typing import Any

import rclpy
from nav_msgs.msg import Path
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSDurabilityPolicy, QoSHistoryPolicy, QoSProfile, QoSReliabilityPolicy

from agri_common.cdr import decode_trajectory, decode_trajectory_ids, encode_trajectory
from agri_common.errors import AgriError
from agri_common.field import Field, load_field
from agri_common.msg_convert import field_from_msg, path_msg
from agri_common.trajectory import Trajectory
from agri_formation.fanout import fan_out, warm_up
from agri_formation.heap import keep_freed_heap
from agri_formation.node_config import PARAMS, build_configs
from agri_msgs.msg import Field as FieldMsg
from agri_msgs.msg import Trajectory as TrajectoryMsg

LATCHED_QOS = QoSProfile(reliability=QoSReliabilityPolicy.RELIABLE, durability=QoSDurabilityPolicy.TRANSIENT_LOCAL,
                         history=QoSHistoryPolicy.KEEP_LAST, depth=1)
FRAME_ID = "map"


class FormationNode(Node):
    """The formation stage on ROS 2 (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__("formation")
        for spec in PARAMS:
            self.declare_parameter(spec.name, spec.default, ParameterDescriptor(
                description=spec.description, read_only=spec.read_only))
        self.cfg, self.mission = build_configs(self._values())
        self.add_on_set_parameters_callback(self._on_set)
        self.field: Field | None = None
        self.pending: Trajectory | None = None
        self.refused = 0
        n = self.cfg.n_drones
        self.ref_pubs = [self.create_publisher(TrajectoryMsg, f"/drone_{i}/reference", LATCHED_QOS) for i in range(n)]
        self.path_pubs = [self.create_publisher(Path, f"/drone_{i}/path", LATCHED_QOS) for i in range(n)]
        field_file = str(self.get_parameter("field_file").value)
        if field_file:
            self.field = load_field(field_file)
            self.get_logger().info(f"field {self.field.name!r} from {field_file}")
        else:
            self.create_subscription(FieldMsg, "/fleet/field", self._on_field, LATCHED_QOS)
        ready_s = warm_up()  # compile or load the kernels now, not on the first plan
        # Raw: the leader trajectory (~15k points) and the references (~20k each) are
        # converted by numpy views of their CDR bytes (agri_common.cdr), ~100x faster than
        # building or reading one TrajectoryPoint object per sample.
        self.create_subscription(TrajectoryMsg, "/fleet/leader_trajectory", self._on_leader, LATCHED_QOS, raw=True)
        self.get_logger().info(f"formation of {n} drones, offsets {self.cfg.offsets_m} m, "
                               f"frame {self.cfg.frame.value}; kernels ready in {ready_s:.2f} s")

    def _values(self, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
        values = {spec.name: self.get_parameter(spec.name).value for spec in PARAMS}
        values.update(overrides or {})
        return values

    def _on_set(self, params: list[Any]) -> SetParametersResult:
        try:
            cfg, mission = build_configs(self._values({p.name: p.value for p in params}))
        except (AgriError, ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        if any(p.name == "field_file" for p in params):
            return SetParametersResult(successful=False, reason="field_file is read at start-up")
        self.cfg, self.mission = cfg, mission
        return SetParametersResult(successful=True)

    def _on_field(self, msg: FieldMsg) -> None:
        try:
            self.field = field_from_msg(msg, source="/fleet/field")
        except AgriError as exc:
            self.get_logger().error(f"refused field: {exc}")
            return
        self.get_logger().info(f"field received: {len(self.field.obstacles)} obstacles")
        if self.pending is not None:
            leader, self.pending = self.pending, None
            self._fan_out(leader)

    def _on_leader(self, data: bytes) -> None:
        try:
            leader = decode_trajectory(data)
        except AgriError as exc:
            self.refused += 1
            try:
                which = f" (plan {decode_trajectory_ids(data)[1]})"
            except AgriError:
                which = ""
            self.get_logger().error(f"refused leader trajectory{which}: {exc}")
            return
        if self.field is None:
            self.get_logger().info(f"plan {leader.plan_id}: waiting for /fleet/field")
            self.pending = leader
            return
        self._fan_out(leader)

    def _fan_out(self, leader: Trajectory) -> None:
        assert self.field is not None
        t0 = time.perf_counter()
        try:
            plan = fan_out(leader, self.field, self.cfg, self.mission)
        except AgriError as exc:
            self.refused += 1
            self.get_logger().error(f"refused plan {leader.plan_id}: {exc}; nothing published")
            return
        t1 = time.perf_counter()
        msgs = [encode_trajectory(t, frame_id=FRAME_ID) for t in plan.trajectories]
        paths = [path_msg(t) for t in plan.trajectories]
        for pub, m in zip(self.ref_pubs, msgs, strict=True):
            pub.publish(m)
        for pub, p in zip(self.path_pubs, paths, strict=True):
            pub.publish(p)
        self.get_logger().info(
            f"plan {leader.plan_id}: {len(msgs)} references, {plan.trajectories[0].n} samples, "
            f"detours {[i for i, d in enumerate(plan.deformed) if d]}, min clearance {plan.min_clearance_m:.3f} m, "
            f"min separation {plan.min_separation_m:.3f} m; fan-out {1e3 * (t1 - t0):.0f} ms, "
            f"messages {1e3 * (time.perf_counter() - t1):.0f} ms"
        )


def main(args: list[str] | None = None) -> None:
    """Entry point (``ros2 run agri_formation formation_node``)."""
    keep_freed_heap()  # re-planning reuses the last plan's memory instead of faulting it in afresh
    rclpy.init(args=args)
    node: FormationNode | None = None
    try:
        node = FormationNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        if rclpy.ok():
            raise  # a real failure; else a signal shut the context down under the executor: a normal stop
    except AgriError as exc:
        print(f"formation_node: {exc}", flush=True)
        raise SystemExit(2) from exc
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()

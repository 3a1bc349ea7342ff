"""controller_container: N drones' controllers in one process, one executor.

Parameters: ``drone_ids`` (list of 0-based indices) plus every controller parameter
of controller_node (same :class:`ControllerParameters`, same
:class:`ControllerRuntime` per drone). Subscribes ``/fleet/state`` once and each
``/drone_<i>/reference``; answers each fleet state k with one ``/fleet/command``
holding the step-k command of every drone that answers (a drone without a reference
under ``require_reference`` does not), and publishes ``/drone_<i>/mission_status``
at ``status_rate_hz``. This is the lockstep transport that reaches the real-time
factor target (one message each way per step).

Hot path: /fleet/state is taken raw (serialized bytes), decoded with the cached
struct codec of :mod:`agri_common.cdr` straight into core states, and the answer
is encoded into one FleetCommand and published as bytes; no rclpy message object
is built per step. The lockstep logic is ControllerRuntime's, unchanged.

References are taken raw too and decoded with one numpy structured view
(:func:`agri_common.cdr.decode_trajectory`, the values of ``trajectory_from_msg``):
a 30k-point reference costs milliseconds instead of seconds.
"""

from __future__ import annotations

import struct

import rclpy
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import ParameterDescriptor
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from agri_common.cdr import decode_fleet_state, decode_reference, encode_fleet_command
from agri_common.errors import AgriError
from agri_common.types import ControlCommand
from agri_msgs.msg import FleetCommand, FleetState, MissionStatus
from agri_msgs.msg import Trajectory as TrajectoryMsg
from agri_smc_controller.controller_node import LATCHED_1, RELIABLE_10, ControllerParameters, status_msg
from agri_smc_controller.params import ControllerSettings
from agri_smc_controller.runtime import ControllerRuntime

COMMAND_PUB_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)


class ControllerContainer(Node):
    """Controllers of several drones behind /fleet/state and /fleet/command.

    ``state_subscription`` False: no /fleet/state subscription and no status timer;
    a process that hosts the sim too calls :meth:`answer`, :meth:`publish_command`
    and :meth:`publish_status` itself (agri_bringup's ``lockstep_fleet``).
    """

    def __init__(self, *, state_subscription: bool = True) -> None:
        super().__init__("controller_container")
        self.declare_parameter("drone_ids", [0, 1, 2, 3, 4], ParameterDescriptor(
            description="0-based indices of the drones this process controls", read_only=True))
        ids = [int(i) for i in self.get_parameter("drone_ids").value]
        if not ids or len(set(ids)) != len(ids) or min(ids) < 0:
            raise ValueError(f"parameter drone_ids={ids} must be distinct indices >= 0")
        self.params = ControllerParameters(self, self._settings_changed)
        settings = self.params.settings
        if not settings.runtime.lockstep:
            raise ValueError("controller_container runs in lockstep only (lockstep:=true); use controller_node")
        self.runtimes = {i: ControllerRuntime(i, settings.make_controller(), settings.runtime) for i in ids}
        self._pending: bytes | None = None
        # a deep writer history, as the sim's /fleet/state (agri_sim.sim_node.HOT_PUBLISH_DEPTH): a
        # lagging reliable reader (the recorder) gets missed commands resent instead of losing them
        self._cmd_pub = self.create_publisher(FleetCommand, "/fleet/command", COMMAND_PUB_QOS)
        self._status_pubs = {
            i: self.create_publisher(MissionStatus, f"/drone_{i}/mission_status", RELIABLE_10) for i in ids
        }
        for i in ids:
            self.create_subscription(TrajectoryMsg, f"/drone_{i}/reference",
                                     lambda data, i=i: self._on_reference(i, data), LATCHED_1, raw=True)
        self.status_period_s = 1.0 / settings.status_rate_hz
        if state_subscription:
            self.create_subscription(FleetState, "/fleet/state", self._on_fleet_state, RELIABLE_10, raw=True)
            self.create_timer(self.status_period_s, self.publish_status)
        self.get_logger().info(f"drones {ids}: method={settings.method.value}")

    def _settings_changed(self, settings: ControllerSettings) -> None:
        for rt in self.runtimes.values():
            rt.replace_controller(settings.make_controller())
        self.get_logger().info(f"controller parameters changed: method={settings.method.value}")

    def _on_reference(self, drone_id: int, data: bytes) -> None:
        try:
            traj, stamp_s = decode_reference(data)
        except (AgriError, ValueError) as exc:
            self.get_logger().error(f"drone {drone_id}: reference rejected: {exc}")
            return
        self.runtimes[drone_id].set_reference(traj, stamp_s)
        self.get_logger().info(f"drone {drone_id}: reference with {traj.n} points, {traj.duration_s:.1f} s")
        if self._pending is not None:
            self._on_fleet_state(self._pending)

    def _on_fleet_state(self, data: bytes) -> None:
        answer = self.answer(data)
        if answer is not None:
            self._cmd_pub.publish(answer)

    def publish_command(self, data: bytes) -> None:
        """Publish a serialized FleetCommand (an :meth:`answer`) on /fleet/command."""
        self._cmd_pub.publish(data)

    def answer(self, data: bytes) -> bytes | None:
        """Serialized FleetCommand answering the serialized FleetState ``data`` (None: nobody answers)."""
        try:
            step, records = decode_fleet_state(data)
        except (struct.error, ValueError) as exc:
            self.get_logger().error(f"fleet state rejected: {exc}", throttle_duration_sec=5.0)
            return None
        (sec, nanosec) = struct.unpack_from("<iI", data, 4)
        out: list[tuple[int, int, ControlCommand]] = []
        waiting = False
        runtimes = self.runtimes
        for rec in records:
            rt = runtimes.get(rec.drone_id)
            if rt is None:
                continue
            cmd = rt.on_state(rec.step, rec.t_s, rec.state)
            if cmd is None:
                waiting = True
                continue
            out.append((rt.drone_id, rec.step, cmd))
        self._pending = data if waiting else None
        if not out:
            return None
        return encode_fleet_command(sec, nanosec, step, out)

    def publish_status(self, stamp: Time | None = None) -> None:
        """Every drone's /drone_<i>/mission_status, stamped ``stamp`` (None: this node's clock now)."""
        if stamp is None:
            stamp = self.get_clock().now().to_msg()
        for i, pub in self._status_pubs.items():
            pub.publish(status_msg(self.runtimes[i], stamp))


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run agri_smc_controller controller_container``."""
    rclpy.init(args=args)
    node: ControllerContainer | None = None
    try:
        node = ControllerContainer()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (AgriError, ValueError) as exc:
        print(f"controller_container: {exc}", flush=True)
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

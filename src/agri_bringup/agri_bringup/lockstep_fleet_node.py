"""lockstep_fleet: ``sim_node`` and ``controller_container`` as two nodes of one process.

``ros2 run agri_bringup lockstep_fleet --ros-args --params-file config/fleet.yaml``
runs :class:`agri_sim.sim_node.SimNode` (node ``sim``) and
:class:`agri_smc_controller.container_node.ControllerContainer` (node
``controller_container``) with their own parameters (sections ``sim`` and
``controller_container`` of the file; ``-p`` overrides reach both nodes, and each
takes only the names it declares). Each still runs alone with ``ros2 run`` of its
own package.

Why: the lockstep exchange between two processes costs a DDS delivery and a
wake-up each way, ~0.5-1 ms per control step on this machine, which alone caps
the real-time factor near 10 (agri_bringup/README.md). Here the sim's state k goes
to the container as the very bytes it publishes on /fleet/state, and the
container's /fleet/command answer, also published, goes back to the sim as the
same bytes: the way rclcpp's intra-process communication hands a message to a
subscriber of the same process. Both topics are still published every step (the
recorder, mission_node and any other subscriber see the same graph), the
lockstep rules of ARCHITECTURE.md are the same code (LockstepGate,
ControllerRuntime), and drones flown by their own ``controller_node`` answer on
``/drone_<i>/command`` over DDS as before. The container does not subscribe to
/fleet/state and the sim not to /fleet/command (they would only get their own
messages back).

Recording (``-p record:=true`` on node ``lockstep_fleet``): the process also hosts
:class:`agri_bringup.recorder_node.RecorderNode` (node ``recorder``, parameters from
its section of the file, ``bag_path`` among them). The hot topics (``/fleet/state``,
``/drone_<i>/state``, ``/clock``, ``/fleet/command``) go into the bag from the loop,
as the bytes published, at their step's sim time; everything else (references,
statuses, plans, per-drone commands) reaches it over DDS as with a separate
recorder. A separate recorder process keeps up with ~600-1000 steps/s only (it
lost 40-56 % of /fleet/state at this layout's rate); in-process it loses none.

Loop: answer every new state at once; the executor (timers, references,
per-drone commands, parameter services) runs one turn with timeout 0 every
``SERVICE_PERIOD_S`` of wall time while the loop is busy, and blocks for events
while it waits (for a plan, or for a per-drone controller). One executor turn
costs ~0.3-0.6 ms of CPU here (rclpy rebuilds its wait set of ~40 entities), as
much as a whole control step, so it cannot run every step. The mission statuses
are published from the loop every ``1 / status_rate_hz`` of sim time (and of
wall time while the sim waits), stamped with the state's sim time.
"""

from __future__ import annotations

import cProfile
import os
import sys
import time

import rclpy
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import ParameterDescriptor
from rclpy._rclpy_pybind11 import RCLError
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from agri_bringup.recorder_node import LocalTopic, RecorderNode
from agri_common.cdr import decode_header_stamp
from agri_common.errors import AgriError
from agri_sim.node_config import StateTransport
from agri_sim.sim_node import HOT_PUBLISH_DEPTH, SimNode
from agri_smc_controller.container_node import ControllerContainer

SERVICE_PERIOD_S = 0.05
"""While stepping, run one executor turn (timeout 0) this often (wall s)."""
IDLE_WAIT_S = 0.01
"""While waiting for an event, block this long per executor turn (wall s)."""
PROFILE_ENV = "AGRI_PROFILE_DIR"
"""When set, the loop runs under cProfile and writes ``lockstep_fleet.<pid>.prof`` there at exit."""


def _hot_topics(sim: SimNode) -> tuple[LocalTopic, ...]:
    """The topics the loop records in-process, with the QoS their publishers offer."""
    depth = HOT_PUBLISH_DEPTH
    topics = [LocalTopic("/fleet/state", "agri_msgs/msg/FleetState", depth=depth),
              LocalTopic("/fleet/command", "agri_msgs/msg/FleetCommand", depth=depth),
              LocalTopic("/clock", "rosgraph_msgs/msg/Clock", reliable=False)]
    if sim.cfg.state_transport is not StateTransport.FLEET:
        topics += [LocalTopic(f"/drone_{i}/state", "agri_msgs/msg/DroneState", depth=depth) for i in range(sim.n)]
    return tuple(topics)


class LockstepFleet:
    """The two nodes and the in-process lockstep hand-over (see the module doc)."""

    def __init__(self) -> None:
        self.node = Node("lockstep_fleet")
        self.node.declare_parameter("record", False, ParameterDescriptor(
            description="host the recorder (node 'recorder', its own parameters) and write the hot topics to "
                        "its bag from the loop", read_only=True))
        self.sim = SimNode(fleet_command_subscription=False)
        if self.sim.cfg.state_transport is StateTransport.DRONE:
            raise ValueError("lockstep_fleet needs state_transport fleet or both (the container reads /fleet/state)")
        if not self.sim.cfg.lockstep:
            raise ValueError("lockstep_fleet runs in lockstep only (sim lockstep:=true)")
        self.container = ControllerContainer(state_subscription=False)
        self.recorder: RecorderNode | None = None
        if bool(self.node.get_parameter("record").value):
            sim = self.sim
            self.recorder = RecorderNode(local_topics=_hot_topics(sim), time_source=lambda: sim.sim_time_ns,
                                         parameter_overrides=[Parameter("use_sim_time", value=False)])
            sim.published = self.recorder.record_local
        self.executor = SingleThreadedExecutor()
        for node in (self.node, self.sim, self.container, self.recorder):
            if node is not None:
                self.executor.add_node(node)
        self._answered_seq = 0  # state_seq counts publications: 0 until the sim publishes state 0
        self._next_status_step = 0
        self._next_status_wall_s = 0.0
        self._status_steps = max(round(self.container.status_period_s * self.sim.cfg.sim.control_rate_hz), 1)
        self.local_steps = 0

    def hand_over(self) -> bool:
        """Answer the sim's latest state if it is new; True when a command went back to the sim."""
        sim = self.sim
        if sim.state_seq == self._answered_seq:
            return False
        self._answered_seq = sim.state_seq
        answer = self.container.answer(sim.last_state)
        k = sim.sim.step_index
        if k >= self._next_status_step or time.monotonic() >= self._next_status_wall_s:
            sec, nanosec = decode_header_stamp(sim.last_state)
            self.container.publish_status(Time(sec=sec, nanosec=nanosec))
            self._next_status_step = k + self._status_steps
            self._next_status_wall_s = time.monotonic() + self.container.status_period_s
        if answer is None:
            return False
        self.container.publish_command(answer)
        if self.recorder is not None:
            self.recorder.record_local("/fleet/command", answer, sim.sim_time_ns)
        sim.on_fleet_command(answer)  # steps when every drone answered: a new state is published
        self.local_steps += 1
        return True

    def spin(self) -> None:
        """Run until the context shuts down."""
        executor = self.executor
        drain = self.recorder.drain if self.recorder is not None else (lambda: None)
        next_service = time.monotonic() + SERVICE_PERIOD_S
        while rclpy.ok():
            if self.hand_over():
                now = time.monotonic()
                if now < next_service:
                    continue
                executor.spin_once(timeout_sec=0.0)
                drain()
                next_service = now + SERVICE_PERIOD_S
            else:
                executor.spin_once(timeout_sec=IDLE_WAIT_S)
                drain()
                next_service = time.monotonic() + SERVICE_PERIOD_S

    def destroy(self) -> None:
        """Close the bag (if recording), then destroy the nodes."""
        if self.recorder is not None:
            self.sim.published = None
            self.recorder.close()
        self.executor.shutdown(timeout_sec=1.0)
        for node in (self.recorder, self.container, self.sim, self.node):
            if node is not None:
                node.destroy_node()


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run agri_bringup lockstep_fleet``; exits 2 on bad parameters."""
    rclpy.init(args=args)
    fleet: LockstepFleet | None = None
    code = 0
    try:
        fleet = LockstepFleet()
        profile_dir = os.environ.get(PROFILE_ENV)
        if profile_dir:
            profiler = cProfile.Profile()
            try:
                profiler.runcall(fleet.spin)
            finally:
                profiler.dump_stats(os.path.join(profile_dir, f"lockstep_fleet.{os.getpid()}.prof"))
        else:
            fleet.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        if rclpy.ok():
            raise  # a real failure; else a signal shut the context down under the executor: a normal stop
    except (AgriError, ParameterException, ValueError) as exc:  # RecorderError is an AgriError
        rclpy.logging.get_logger("lockstep_fleet").error(f"lockstep_fleet does not start: {exc}")
        code = 2
    except Exception:
        if rclpy.ok():  # a SIGINT while publishing ("context is invalid") is a normal stop
            raise
    finally:
        if fleet is not None:
            fleet.destroy()
        rclpy.try_shutdown()
    if code:
        sys.exit(code)


if __name__ == "__main__":
    main()

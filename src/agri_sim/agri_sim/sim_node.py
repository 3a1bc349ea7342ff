"""sim_node: one node flying n simulated drones (the FleetSim core) on ROS 2.

Topics (ARCHITECTURE.md): subscribes ``/drone_<i>/command`` (agri_msgs/DroneCommand)
and ``/fleet/command`` (agri_msgs/FleetCommand); publishes ``/drone_<i>/state``
and/or ``/fleet/state`` (``state_transport``) and ``/clock``. Parameters: see
:mod:`agri_sim.node_config`; they are read at start-up and refused on set.

Lockstep (default): state k is published (stamp k / control_rate_hz) and
republished every ``resend_period_s`` while waiting; the sim steps when every
drone's step-k command has arrived or the drone is lost (``lockstep_drone_timeout_s``,
see :mod:`agri_sim.lockstep`). Real-time: steps on the wall clock with the latest
commands; a drone silent for ``command_timeout_s`` holds. A hold is logged once
and reported in the state (``holding``, mode "HOLD"). Commands with NaN/inf or an
unknown drone id are refused, counted and logged (throttled). The node's own
timers run on the steady wall clock.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any

import rclpy
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy._rclpy_pybind11 import RCLError
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSDurabilityPolicy, QoSHistoryPolicy, QoSProfile, QoSReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg

from agri_common.cdr import (
    CommandRecord,
    DroneStateRow,
    decode_drone_command,
    decode_fleet_command,
    encode_clock,
    encode_drone_state,
    encode_fleet_state,
)
from agri_common.errors import AgriError
from agri_common.msg_convert import NS_PER_S
from agri_common.vehicle import VehicleParams, load_vehicle
from agri_msgs.msg import DroneCommand, DroneState, FleetCommand, FleetState
from agri_sim.errors import SimCommandError, SimConfigError
from agri_sim.fleet import FleetSim
from agri_sim.lockstep import CommandRow, LockstepGate, Offer, Pacer, RealtimeWatchdog
from agri_sim.node_config import (
    BASE_SPECS,
    START_GATE_PARAM,
    StateTransport,
    build_config,
    missing_subscribers,
    parameter_specs,
)

STATE_QOS = QoSProfile(reliability=QoSReliabilityPolicy.RELIABLE, durability=QoSDurabilityPolicy.VOLATILE,
                       history=QoSHistoryPolicy.KEEP_LAST, depth=10)
HOT_PUBLISH_DEPTH = 1000
"""History of the /fleet/state and /drone_<i>/state writers (10 s at 100 Hz): a reliable reader
that lags (the recorder, at a real-time factor of 10-20, 1000-2000 states per wall second) gets
the states it missed resent instead of losing them to a 10-deep history. Depth is not part of
QoS matching; subscribers keep depth 10."""
STATE_PUB_QOS = QoSProfile(reliability=QoSReliabilityPolicy.RELIABLE, durability=QoSDurabilityPolicy.VOLATILE,
                           history=QoSHistoryPolicy.KEEP_LAST, depth=HOT_PUBLISH_DEPTH)
CLOCK_QOS = QoSProfile(reliability=QoSReliabilityPolicy.BEST_EFFORT, durability=QoSDurabilityPolicy.VOLATILE,
                       history=QoSHistoryPolicy.KEEP_LAST, depth=10)
CHECK_PERIOD_S = 0.02
GATE_CHECK_PERIOD_S = 0.05
"""How often the start gate looks at the state topics' subscribers (wall s)."""
LOG_THROTTLE_S = 5.0


def _row(rec: CommandRecord) -> CommandRow:
    mx, my, mz = rec.moment_body_nm
    return CommandRow(rec.collective_thrust_n, mx, my, mz, rec.spray, rec.hold)


class SimNode(Node):
    """The simulator node (see module doc). Raises SimConfigError on bad parameters.

    ``fleet_command_subscription`` False: no /fleet/command subscription; a process
    that hosts the controllers too hands their commands to :meth:`on_fleet_command`
    directly (agri_bringup's ``lockstep_fleet``). ``last_state`` holds the latest
    published FleetState bytes and ``state_seq`` counts the publications.
    """

    def __init__(self, *, fleet_command_subscription: bool = True) -> None:
        super().__init__("sim")
        specs = {s.name: s for s in BASE_SPECS}
        vehicle_file = self._declare(specs["vehicle_file"].name, "", specs["vehicle_file"].description)
        n = self._declare("n_drones", specs["n_drones"].default, specs["n_drones"].description)
        try:
            base = load_vehicle(vehicle_file) if vehicle_file else VehicleParams()
        except AgriError as exc:
            raise SimConfigError(str(exc)) from exc
        values: dict[str, Any] = {"vehicle_file": vehicle_file, "n_drones": n}
        for spec in parameter_specs(base, n if isinstance(n, int) else 1):
            if spec.name not in values:
                values[spec.name] = self._declare(spec.name, spec.default, spec.description)
        gate_text = ParameterDescriptor(
            description="start gate: node names (name or /ns/name) that must subscribe to the state topics before "
                        "state 0 is published (a recorder that must see the whole run); empty: start at once")
        gate = self.declare_parameter(START_GATE_PARAM, Parameter.Type.STRING_ARRAY, gate_text)
        values[START_GATE_PARAM] = gate.value
        cfg = build_config(values)
        self.cfg = cfg
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.sim = FleetSim(cfg.vehicle, cfg.disturbance, cfg.n_drones, cfg.initial_positions_m,
                            config=cfg.sim, initial_yaw_rad=cfg.initial_yaw_rad)
        self.n = cfg.n_drones
        self.refused_non_finite = 0
        self.refused_unknown = 0
        self._pub_drone = cfg.state_transport in (StateTransport.DRONE, StateTransport.BOTH)
        self._pub_fleet = cfg.state_transport in (StateTransport.FLEET, StateTransport.BOTH)
        self._state_pubs = [self.create_publisher(DroneState, f"/drone_{i}/state", STATE_PUB_QOS)
                            for i in range(self.n)] if self._pub_drone else []
        self._fleet_pub = self.create_publisher(FleetState, "/fleet/state", STATE_PUB_QOS) if self._pub_fleet else None
        self._clock_pub = self.create_publisher(ClockMsg, "/clock", CLOCK_QOS)
        for i in range(self.n):
            self.create_subscription(DroneCommand, f"/drone_{i}/command",
                                     lambda data, i=i: self._on_drone_command(i, data), STATE_QOS, raw=True)
        if fleet_command_subscription:
            self.create_subscription(FleetCommand, "/fleet/command", self.on_fleet_command, STATE_QOS, raw=True)
        self.last_state = b""
        self.state_seq = 0
        self.sim_time_ns = 0
        """Sim time of the latest published state (ns)."""
        self.published: Callable[[str, bytes, int], None] | None = None
        """Called with (topic, serialized message, sim time ns) for every message published (an in-process
        recorder: ``agri_bringup lockstep_fleet``)."""
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        now = time.monotonic()
        self.gate = LockstepGate(self.n, cfg.lockstep_drone_timeout_s)
        self.pacer = Pacer(cfg.max_real_time_factor, cfg.sim.control_dt_s)
        self.watchdog = RealtimeWatchdog(self.n, cfg.command_timeout_s, now)
        self._last_publish_s = now
        self._gate_since_s = now
        self._gate_timer: Any = None
        if cfg.wait_for_subscribers:
            self.get_logger().info(f"start gate: state 0 waits for subscribers {list(cfg.wait_for_subscribers)}")
            self._gate_timer = self.create_timer(GATE_CHECK_PERIOD_S, self._check_start_gate, clock=steady)
        else:
            self._start(now)
        self.get_logger().info(
            f"sim: {self.n} drones, {'lockstep' if cfg.lockstep else 'real-time'}, control "
            f"{cfg.sim.control_rate_hz:g} Hz, RK4 {cfg.sim.integration_rate_hz:g} Hz, state on "
            f"{cfg.state_transport.value}, seed {cfg.disturbance.seed}"
        )

    # ------------------------------------------------------------- start
    def _start(self, now_s: float) -> None:
        """Publish state 0 and start stepping (lockstep gate, or the real-time timer)."""
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.watchdog = RealtimeWatchdog(self.n, self.cfg.command_timeout_s, now_s)
        self._publish_state()
        if self.cfg.lockstep:
            self.gate.begin(0, now_s)
            self.create_timer(min(CHECK_PERIOD_S, self.cfg.resend_period_s), self._on_check, clock=steady)
        else:
            self.create_timer(self.cfg.sim.control_dt_s, self._on_realtime_tick, clock=steady)

    def _state_topics(self) -> list[str]:
        topics = [f"/drone_{i}/state" for i in range(self.n)] if self._pub_drone else []
        return (["/fleet/state"] if self._pub_fleet else []) + topics

    def _state_publishers(self) -> list[Any]:
        return ([self._fleet_pub] if self._fleet_pub is not None else []) + list(self._state_pubs)

    def _check_start_gate(self) -> None:
        now = time.monotonic()
        subs = {t: [(e.node_namespace, e.node_name) for e in self.get_subscriptions_info_by_topic(t)]
                for t in self._state_topics()}
        missing = missing_subscribers(self.cfg.wait_for_subscribers, subs)
        if not missing and any(pub.get_subscription_count() < len(subs[pub.topic_name])
                               for pub in self._state_publishers()):
            missing = ["(DDS match pending)"]  # in the graph, not matched yet: state 0 would not reach them
        timeout_s = self.cfg.wait_for_subscribers_timeout_s
        timed_out = timeout_s > 0.0 and now - self._gate_since_s >= timeout_s
        if missing and not timed_out:
            return
        if missing:
            self.get_logger().warning(f"start gate: {missing} did not subscribe within {timeout_s:g} s; starting")
        else:
            self.get_logger().info(f"start gate open after {now - self._gate_since_s:.2f} s")
        self._gate_timer.cancel()
        self.destroy_timer(self._gate_timer)
        self._start(now)

    @property
    def started(self) -> bool:
        """State 0 is out (the start gate, if any, has opened)."""
        return self.state_seq > 0

    # ------------------------------------------------------------- parameters
    def _declare(self, name: str, default: Any, description: str) -> Any:
        return self.declare_parameter(name, default, ParameterDescriptor(description=description)).value

    def _on_set_parameters(self, params: list[Any]) -> SetParametersResult:
        names = ", ".join(p.name for p in params)
        return SetParametersResult(successful=False,
                                   reason=f"sim_node reads its parameters at start-up only ({names}); restart it")

    # --------------------------------------------------------------- commands
    def _offer(self, m: CommandRecord, now_s: float) -> None:
        row = _row(m)
        if self.cfg.lockstep:
            result = self.gate.offer(m.drone_id, m.step, row)
        else:
            result = self.watchdog.offer(m.drone_id, row, now_s)
        if result is Offer.NON_FINITE:
            self.refused_non_finite += 1
            self.get_logger().warning(
                f"refused a command with NaN/inf for drone {m.drone_id} ({self.refused_non_finite} so far)",
                throttle_duration_sec=LOG_THROTTLE_S)
        elif result is Offer.UNKNOWN_DRONE:
            self.refused_unknown += 1
            self.get_logger().warning(
                f"refused a command for unknown drone id {m.drone_id} (fleet of {self.n}; "
                f"{self.refused_unknown} so far)", throttle_duration_sec=LOG_THROTTLE_S)
        elif result is Offer.REJOINED:
            self.get_logger().info(f"drone {m.drone_id}: commands are back at step {self.gate.step}, it rejoins")

    def _on_drone_command(self, topic_id: int, data: bytes) -> None:
        now = time.monotonic()
        rec = decode_drone_command(data)
        if rec.drone_id != topic_id:
            self.refused_unknown += 1
            self.get_logger().warning(
                f"refused a command for drone {rec.drone_id} on /drone_{topic_id}/command "
                f"({self.refused_unknown} refused ids so far)", throttle_duration_sec=LOG_THROTTLE_S)
            return
        self._offer(rec, now)
        if self.cfg.lockstep:
            self._maybe_step(now)

    def on_fleet_command(self, data: bytes) -> None:
        """Take a serialized FleetCommand (the /fleet/command callback); steps when the gate is full."""
        now = time.monotonic()
        for c in decode_fleet_command(data)[1]:
            self._offer(c, now)
        if self.cfg.lockstep:
            self._maybe_step(now)

    # --------------------------------------------------------------- stepping
    def _maybe_step(self, now_s: float) -> None:
        if not self.gate.ready():
            return
        wait_s = self.pacer.wait_s(now_s)
        if wait_s > 0.0:  # max_real_time_factor: at most one step spacing (control_dt / factor)
            time.sleep(wait_s)
            now_s = time.monotonic()
        self._step(self.gate.cmd, self.gate.hold_mask())
        self.pacer.stepped(now_s)
        self.gate.begin(self.sim.step_index, now_s)

    def _step(self, cmd: Any, hold: Any) -> None:
        try:
            self.sim.step_array(cmd, hold)
        except SimCommandError as exc:  # cannot happen: the gate and the watchdog filter non-finite rows
            self.get_logger().error(f"step refused: {exc}")
            return
        self._publish_state()

    def _on_check(self) -> None:
        now = time.monotonic()
        for i in self.gate.check_lost(now):
            self.get_logger().warning(
                f"drone {i}: no command for step {self.gate.step} within "
                f"{self.cfg.lockstep_drone_timeout_s:g} s: lost, it holds (hover in place, spray off)")
        if self.gate.ready():
            self._maybe_step(now)
        elif now - self._last_publish_s >= self.cfg.resend_period_s:
            self._publish_state()

    def _on_realtime_tick(self) -> None:
        started, resumed = self.watchdog.update(time.monotonic())
        for i in started:
            self.get_logger().warning(
                f"drone {i}: no command for {self.cfg.command_timeout_s:g} s: it holds (hover in place, spray off)")
        for i in resumed:
            self.get_logger().info(f"drone {i}: commands are back, hold ends")
        self._step(self.watchdog.cmd, self.watchdog.hold_mask())

    # ------------------------------------------------------------- publishing
    def _publish_state(self) -> None:
        """State k on the configured topics and /clock, CDR-encoded from the arrays (see agri_common.cdr)."""
        sim = self.sim
        k = sim.step_index
        ns = round(k * NS_PER_S / self.cfg.sim.control_rate_hz)
        self.sim_time_ns = ns
        sec, nanosec = ns // NS_PER_S, ns % NS_PER_S
        rows = sim.state_array(copy=False).tolist()
        dry_kg, rho = self.cfg.vehicle.dry_mass_kg, self.cfg.vehicle.liquid_density_kg_per_l
        spraying = sim.spraying().tolist()
        landed = sim.landed.tolist()
        holding = sim.holding.tolist()
        out = []
        for i in range(self.n):
            r = rows[i]
            values = r[:12]  # position, velocity, attitude, body rates, then mass_kg, tank_l
            values.append(dry_kg + rho * max(r[12], 0.0))  # as VehicleParams.mass_kg
            values.append(r[12])
            mode = "HOLD" if holding[i] else ("LANDED" if landed[i] else "SIM")
            out.append(DroneStateRow(drone_id=i, values=values, spraying=spraying[i], armed=True, mode=mode,
                                     link_ok=True, healthy=True, holding=holding[i], landed=landed[i]))
        tap = self.published
        if self._pub_drone:
            for pub, row in zip(self._state_pubs, out, strict=True):
                data = encode_drone_state(sec, nanosec, k, row)
                pub.publish(data)
                if tap is not None:
                    tap(pub.topic_name, data, ns)
        if self._fleet_pub is not None:
            self.last_state = encode_fleet_state(sec, nanosec, k, out)
            self._fleet_pub.publish(self.last_state)
            if tap is not None:
                tap("/fleet/state", self.last_state, ns)
        self.state_seq += 1
        clock = encode_clock(sec, nanosec)
        self._clock_pub.publish(clock)
        if tap is not None:
            tap("/clock", clock, ns)
        self._last_publish_s = time.monotonic()


def measure_step_cost_us(n_drones: int, transport: str, steps: int = 2000) -> float:
    """Wall time (us) of one lockstep step inside sim_node: decode a /fleet/command,
    step the core, encode and publish the states and /clock. In-process, no
    subscribers (the benchmark runs it with discovery off); the inter-process
    round trip (~1 ms here) comes on top. Median over 5 blocks (the machine is shared)."""
    from rclpy.serialization import serialize_message

    rclpy.init(args=["--ros-args", "-p", f"n_drones:={n_drones}", "-p", f"state_transport:={transport}",
                     "--log-level", "warn"])
    try:
        node = SimNode()
        fleet = FleetCommand()
        cmds = [DroneCommand(drone_id=i, collective_thrust=0.0) for i in range(n_drones)]
        blobs = []
        for k in range(steps):
            for c in cmds:
                c.step = k
            fleet.step = k
            fleet.commands = cmds
            blobs.append(serialize_message(fleet))
        block = max(steps // 5, 1)
        costs = []
        for first in range(0, steps - block + 1, block):
            start = time.perf_counter()
            for blob in blobs[first:first + block]:
                node.on_fleet_command(blob)
            costs.append((time.perf_counter() - start) / block)
        if node.sim.step_index != block * len(costs):
            raise RuntimeError(f"lockstep did not advance: {node.sim.step_index} of {steps} steps")
        node.destroy_node()
    finally:
        rclpy.try_shutdown()
    return sorted(costs)[len(costs) // 2] * 1e6


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run agri_sim sim_node``; exits 2 on bad parameters."""
    rclpy.init(args=args)
    node: SimNode | None = None
    code = 0
    try:
        node = SimNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        if rclpy.ok():
            raise  # a real failure; else a signal shut the context down under the executor: a normal stop
    except (AgriError, ParameterException) as exc:
        rclpy.logging.get_logger("sim").error(f"sim_node does not start: {exc}")
        code = 2
    except Exception:
        # A SIGINT shuts the context down while a callback may still be publishing
        # ("publisher's context is invalid"): that is a normal stop, not a crash.
        if rclpy.ok():
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    if code:
        sys.exit(code)


if __name__ == "__main__":
    main()

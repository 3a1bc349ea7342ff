"""mission_node: watches every drone's /drone_<i>/mission_status, logs the fleet's
progress, reports dead controllers, and ends the run when every drone has landed.
In the MAVLink backends it also gives the fleet one start (``start_barrier``: core
``start_barrier``) and holds, rewinds and resumes the fleet as one (``fleet_hold``: core
``fleet_hold``; /drone_<i>/flight_health in, /fleet/hold out, /fleet/release to take a lost
drone out of the watch).

``ros2 run agri_bringup mission_node --ros-args -p n_drones:=5``. With
``exit_on_complete`` it exits 0 when every drone landed, 3 when the live ones
landed but some controllers died (so ``scripts/fleet.sh`` can shut the fleet
down). ``summary_file`` gets a JSON summary (outcome, sim and wall time,
real-time factor, dead drones and, with ``measure_roundtrip``, the control-step
round trip seen on /fleet/state -> /fleet/command). Core: ``mission_monitor``.
"""

from __future__ import annotations

import json
import struct
import time
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import ParameterDescriptor
from rclpy._rclpy_pybind11 import RCLError
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool

from agri_bringup.errors import MissionConfigError
from agri_bringup.fleet_hold import FleetHoldSupervisor, HoldConfig
from agri_bringup.mission_monitor import FleetMonitor, FleetReport, MonitorConfig, Outcome
from agri_bringup.start_barrier import StartBarrier
from agri_common.msg_convert import fleet_hold_to_msg
from agri_msgs.msg import FleetCommand, FleetHold, FleetState, FlightHealth, MissionStatus
from agri_msgs.srv import ReleaseDrone

RELIABLE_10 = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
EXIT_COMPLETE, EXIT_LOSSES = 0, 3
_PARAMS: dict[str, tuple[Any, str]] = {
    "n_drones": (5, "number of drones watched (/drone_0 .. /drone_<n-1>)"),
    "status_timeout_s": (3.0, "a controller silent this long (wall s and sim s) after being heard is dead"),
    "report_period_s": (1.0, "period of the progress line (wall s)"),
    "summary_file": ("", "write a JSON summary here at the end ('' = none)"),
    "measure_roundtrip": (False, "time /fleet/state step k -> /fleet/command step k (bench only)"),
    "exit_on_complete": (True, "exit when every live drone has landed"),
    "max_sim_time_s": (0.0, "end the run at this sim time, outcome 'time_limit' (0: no limit; benches)"),
    "status_clock": ("sim", "the controllers stamp their statuses with 'sim' time (lockstep sim, from 0) or 'wall' "
                            "time (MAVLink backends): mission time is then counted from the first status"),
}
CLOCKS = ("sim", "wall")
_DONE_PHASES = (MissionStatus.PHASE_LANDING, MissionStatus.PHASE_LANDED)
_BARRIER: dict[str, tuple[Any, str]] = {
    "start_barrier": (False, "MAVLink backends: once every drone's bridge reports 'ready' (at its take-off height), "
                             "publish one /fleet/start for the whole fleet"),
    "start_delay_s": (2.0, "start barrier: /fleet/start is this long after the last drone is ready (wall s)"),
    "start_barrier_timeout_s": (120.0, "start barrier: after this long (wall s) from the first ready drone, start "
                                       "the ready ones anyway, with an error"),
}
_PARAMS.update(_BARRIER)
_HOLD: dict[str, tuple[Any, str]] = {
    "fleet_hold": (False, "MAVLink backends: hold the whole fleet on /fleet/hold when a drone's bridge stops flying "
                          "its reference (/drone_<i>/flight_health), rewind it to a drone that stopped behind, and "
                          "resume it when every drone is back"),
    "fleet_hold_stale_s": (1.5, "fleet hold: a bridge silent this long (wall s) is taken as not flying"),
    "fleet_hold_resume_after_s": (2.0, "fleet hold: every drone flying for this long (wall s) before the fleet "
                                       "goes on"),
    "fleet_hold_ramp_s": (3.0, "fleet hold: seconds for the reference clock to ramp from full speed to a stop (and "
                               "back); 3 s: at most 2 m/s^2 of deceleration along the path at the 4 m/s cruise"),
}
_PARAMS.update(_HOLD)
LATCHED_1 = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def cdr_step(data: bytes) -> int:
    """``step`` of a serialised FleetState/FleetCommand: after the header (stamp, frame_id)."""
    (n,) = struct.unpack_from("<I", data, 12)
    off = 16 + n
    off = ((off - 4 + 7) & ~7) + 4  # CDR aligns uint64 to 8 from the start of the payload (after 4 bytes)
    return int(struct.unpack_from("<Q", data, off)[0])


class MissionNode(Node):
    """Mission watcher (see the module doc)."""

    def __init__(self) -> None:
        super().__init__("mission")
        for name, (default, text) in _PARAMS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=text, read_only=True))
        p = self.get_parameter
        period_s = float(p("report_period_s").value)
        if not period_s > 0.0:
            raise MissionConfigError(f"parameter report_period_s={period_s} must be > 0")
        self.config = MonitorConfig(int(p("n_drones").value), float(p("status_timeout_s").value))
        self.monitor = FleetMonitor(self.config)
        self.summary_file = str(p("summary_file").value)
        self.exit_on_complete = bool(p("exit_on_complete").value)
        self.max_sim_time_s = float(p("max_sim_time_s").value)
        self.clock = str(p("status_clock").value)
        if self.clock not in CLOCKS:
            raise MissionConfigError(f"parameter status_clock={self.clock!r} must be one of {', '.join(CLOCKS)}")
        self._epoch_s: float | None = None if self.clock == "wall" else 0.0
        """Status stamp of mission time 0: 0 on sim time, the first status's stamp on wall time."""
        self.exit_code: int | None = None
        self._wall0 = time.monotonic()
        # (sim s, wall s) of the first status with a sim time > 0 and of the latest sim time seen
        self._first: tuple[float, float] | None = None
        self._last: tuple[float, float] = (0.0, self._wall0)
        for i in range(self.config.n_drones):
            self.create_subscription(MissionStatus, f"/drone_{i}/mission_status",
                                     lambda m, i=i: self._on_status(i, m), RELIABLE_10)
        self._state_wall: dict[int, float] = {}
        self._rtt_s: list[float] = []
        if bool(p("measure_roundtrip").value):
            self.create_subscription(FleetState, "/fleet/state", self._on_state_raw, RELIABLE_10, raw=True)
            self.create_subscription(FleetCommand, "/fleet/command", self._on_command_raw, RELIABLE_10, raw=True)
        self._start_pub = None
        self.start_delay_s = float(p("start_delay_s").value)
        self.barrier: StartBarrier | None = None
        if bool(p("start_barrier").value):
            if not self.start_delay_s >= 0.0:
                raise MissionConfigError("start_delay_s must be >= 0")
            self.barrier = StartBarrier(self.config.n_drones, float(p("start_barrier_timeout_s").value))
            self._start_pub = self.create_publisher(Time, "/fleet/start", LATCHED_1)
            for i in range(self.config.n_drones):
                self.create_subscription(Bool, f"/drone_{i}/ready", lambda m, i=i: self._on_ready(i, m), LATCHED_1)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.hold: FleetHoldSupervisor | None = None
        if bool(p("fleet_hold").value):
            self.hold = FleetHoldSupervisor(HoldConfig(
                self.config.n_drones, stale_s=float(p("fleet_hold_stale_s").value),
                resume_after_s=float(p("fleet_hold_resume_after_s").value), ramp_s=float(p("fleet_hold_ramp_s").value)))
            self._hold_pub = self.create_publisher(FleetHold, "/fleet/hold", LATCHED_1)
            for i in range(self.config.n_drones):
                self.create_subscription(FlightHealth, f"/drone_{i}/flight_health",
                                         lambda m, i=i: self._on_flight_health(i, m), RELIABLE_10)
            self._hold_timer = self.create_timer(0.1, self._check_fleet_hold, clock=steady)
            self.create_service(ReleaseDrone, "/fleet/release", self._on_release)
        self._timer = self.create_timer(period_s, self._tick, clock=steady)
        self.get_logger().info(f"watching {self.config.n_drones} drones")

    def _sim_s(self) -> float:
        """Mission (sim) time: the latest status stamp (the controllers stamp them with sim time).

        Read from the statuses rather than /clock: a /clock subscriber runs a callback
        every control step (thousands per wall second at a high real-time factor)."""
        return self._last[0]

    def _on_status(self, drone_id: int, msg: MissionStatus) -> None:
        wall = time.monotonic()
        stamp_s = float(msg.header.stamp.sec) + float(msg.header.stamp.nanosec) * 1e-9
        if self._epoch_s is None:
            self._epoch_s = stamp_s
        stamp_s -= self._epoch_s  # mission time
        if stamp_s > self._last[0]:
            self._last = (stamp_s, wall)
            if self._first is None:
                self._first = self._last
        if self.hold is not None and (int(msg.phase) in _DONE_PHASES or float(msg.progress_pct) >= 100.0):
            self.hold.mark_done(drone_id)
        if not self.monitor.on_status(drone_id, int(msg.phase), float(msg.progress_pct), str(msg.detail),
                                      wall, sim_s=self._sim_s()):
            self.get_logger().warning(f"drone {drone_id}: status with unknown phase {msg.phase}",
                                      throttle_duration_sec=5.0)
        if self.exit_code is None and 0.0 < self.max_sim_time_s <= self._last[0]:
            self._finish(self.monitor.report(wall, self._last[0]), *self._last)

    def _ros_s(self) -> float:
        return float(self.get_clock().now().nanoseconds) * 1e-9

    def _on_flight_health(self, drone_id: int, msg: FlightHealth) -> None:
        if self.hold is not None:
            self.hold.on_health(drone_id, bool(msg.flying), self._ros_s(), link_ok=bool(msg.link_ok),
                                rejoin_lag_s=float(msg.rejoin_lag_s))

    def _on_release(self, request: Any, response: Any) -> Any:
        assert self.hold is not None
        try:
            response.message = self.hold.release(int(request.drone_id))
            response.success = True
            self.get_logger().warning(response.message)
        except MissionConfigError as exc:
            response.success, response.message = False, str(exc)
        return response

    def _check_fleet_hold(self) -> None:
        if self.hold is None or (event := self.hold.step(self._ros_s())) is None:
            return
        if event.hold and event.drones:
            self.get_logger().error(f"{event.message}: every drone holds on the reference clock")
        elif event.hold:
            self.get_logger().warning(event.message)
        else:
            self.get_logger().info(event.message)
        self._hold_pub.publish(fleet_hold_to_msg(event.clock, stamp=self.get_clock().now().to_msg()))

    def _on_ready(self, drone_id: int, msg: Bool) -> None:
        if self.barrier is None:
            return
        if msg.data and self.barrier.mark_ready(drone_id, time.monotonic()):
            self.get_logger().info(f"drone {drone_id}: ready at its take-off height "
                                   f"({len(self.barrier.ready_since_s)} of {self.config.n_drones})")
        self._check_start_barrier()

    def _check_start_barrier(self) -> None:
        """Publish /fleet/start once every drone is ready (or, after the timeout, the ready ones are)."""
        if self._start_pub is None or self.barrier is None or (opened := self.barrier.check(time.monotonic())) is None:
            return
        if opened.missing:
            self.get_logger().error(f"start barrier: drones {list(opened.missing)} not ready after "
                                    f"{opened.waited_s:.0f} s: starting the others; a late drone flies on its own "
                                    "clock")
        start = self.get_clock().now() + Duration(nanoseconds=round(self.start_delay_s * 1e9))
        self._start_pub.publish(start.to_msg())
        self.get_logger().info(f"fleet start in {self.start_delay_s:.1f} s "
                               f"({len(self.barrier.ready_since_s)} drones ready)")

    def _on_state_raw(self, data: bytes) -> None:
        self._state_wall.setdefault(cdr_step(data), time.perf_counter())

    def _on_command_raw(self, data: bytes) -> None:
        t_state = self._state_wall.pop(cdr_step(data), None)
        if t_state is not None:
            self._rtt_s.append(time.perf_counter() - t_state)
        if len(self._state_wall) > 1000:
            self._state_wall.clear()

    def _tick(self) -> None:
        self._check_start_barrier()
        wall = time.monotonic()
        sim = self._sim_s()
        rep = self.monitor.report(wall, sim)
        for i in rep.newly_dead:
            v = rep.drones[i]
            self.get_logger().error(
                f"drone {i}: controller dead (no mission status for {self.config.status_timeout_s:.1f} s, "
                f"last phase {v.phase.name if v.phase else 'none'}, {v.progress_pct:.1f} %); its drone holds")
        for i, silent_s in rep.newly_back:
            v = rep.drones[i]
            self.get_logger().warning(
                f"drone {i}: controller back after {silent_s:.1f} s without mission status "
                f"(phase {v.phase.name if v.phase else 'none'}, {v.progress_pct:.1f} %)")
        self.get_logger().info(rep.line(sim if sim > 0 else None, label="sim" if self.clock == "sim" else "t"))
        if self.exit_code is None and rep.outcome is not Outcome.RUNNING:
            self._finish(rep, *self._last)

    def _finish(self, rep: FleetReport, sim_s: float, wall_s: float) -> None:
        losses = rep.outcome is Outcome.COMPLETE_WITH_LOSSES
        outcome = "time_limit" if rep.outcome is Outcome.RUNNING else rep.outcome.value
        self.get_logger().info(f"mission {outcome}: {'sim' if self.clock == 'sim' else 'mission time'} {sim_s:.1f} s"
                               + (f", dead controllers {list(rep.dead)}" if losses else ""))
        if self.summary_file:
            self._write_summary(rep, outcome, sim_s, wall_s)
        if self.exit_on_complete:
            self.exit_code = EXIT_LOSSES if losses else EXIT_COMPLETE

    def _write_summary(self, rep: FleetReport, outcome: str, sim_s: float, wall_s: float) -> None:
        rtf = float("nan")
        if self._first is not None and wall_s > self._first[1]:
            rtf = (sim_s - self._first[0]) / (wall_s - self._first[1])
        rtt_ms = np.asarray(self._rtt_s) * 1e3
        summary = {
            # sim_time_s: mission time; on the wall clock (status_clock wall) since the first status
            "outcome": outcome, "clock": self.clock, "sim_time_s": sim_s, "wall_s": wall_s - self._wall0, "rtf": rtf,
            # time.monotonic() (shared by the processes of one host) and sim time of the first
            # status with a sim time > 0, and of the last one: the bench splits start-up from flying
            "flight_start_monotonic_s": self._first[1] if self._first else None,
            "flight_start_sim_s": self._first[0] if self._first else None,
            "end_monotonic_s": wall_s,
            "dead_drones": list(rep.dead),
            "phases": [d.phase.name if d.phase else None for d in rep.drones],
            "fleet_holds": self.hold.clock.hold_count if self.hold is not None else 0,
            "fleet_hold_lost_s": self.hold.clock.lost_s(self._ros_s()) if self.hold is not None else 0.0,
            "roundtrip_count": int(rtt_ms.size),
            "roundtrip_median_ms": float(np.median(rtt_ms)) if rtt_ms.size else None,
            "roundtrip_p99_ms": float(np.percentile(rtt_ms, 99)) if rtt_ms.size else None,
        }
        path = Path(self.summary_file)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(path.suffix + ".tmp")
            tmp.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
            tmp.replace(path)
        except OSError as exc:
            self.get_logger().error(f"{path}: cannot write the summary: {exc}")


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run agri_bringup mission_node``."""
    rclpy.init(args=args)
    node: MissionNode | None = None
    code = 0
    try:
        node = MissionNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while rclpy.ok() and node.exit_code is None:
            executor.spin_once(timeout_sec=0.2)
        code = node.exit_code or 0
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        if rclpy.ok():
            raise  # a real failure; else a signal shut the context down under the executor: a normal stop
    except MissionConfigError as exc:
        print(f"mission_node: {exc}", flush=True)
        code = 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    raise SystemExit(code)


if __name__ == "__main__":
    main()

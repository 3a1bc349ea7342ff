"""A watcher node for the paper bench: waits until every drone's mission status says
LANDED and the sim ran a little longer, printing progress; gives up on a wall timeout or a stall."""

from __future__ import annotations

import time
from collections.abc import Callable

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from agri_common.msg_convert import duration_to_seconds
from agri_common.types import Phase
from agri_msgs.msg import MissionStatus

_DONE_PHASES = (int(Phase.LANDED),)


def wait_for_mission_end(
    n_drones: int, timeout_s: float, alive: Callable[[], bool], report: Callable[[str], None],
    *, report_period_s: float = 10.0, stall_s: float = 90.0, settle_s: float = 2.0,
) -> bool:
    """True when every drone reported LANDED and ``settle_s`` more sim time passed (the
    controller reports LANDED before the sim's touchdown); False on timeout, when
    ``alive()`` turns False, or when no drone's progress changed for ``stall_s`` (wall)."""
    rclpy.init()
    try:
        node = rclpy.create_node("bench_watch")
        phase = [-1] * n_drones
        progress = [0.0] * n_drones

        def on_status(i: int, msg: MissionStatus) -> None:
            phase[i] = int(msg.phase)
            progress[i] = float(msg.progress_pct)

        clock = [0.0]
        node.create_subscription(Clock, "/clock", lambda m: clock.__setitem__(0, duration_to_seconds(m.clock)),
                                 QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        landed_at: list[float] = []
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        for i in range(n_drones):
            node.create_subscription(MissionStatus, f"/drone_{i}/mission_status",
                                     lambda m, i=i: on_status(i, m), qos)
        ex = SingleThreadedExecutor()
        ex.add_node(node)
        t0 = time.monotonic()
        last = t0
        seen = list(progress)
        moved = t0
        while time.monotonic() - t0 < timeout_s and alive():
            ex.spin_once(timeout_sec=0.2)
            if all(p in _DONE_PHASES for p in phase):
                if not landed_at:
                    landed_at.append(clock[0])
                    moved = time.monotonic()
                if clock[0] >= landed_at[0] + settle_s:
                    return True
            if progress != seen:
                seen, moved = list(progress), time.monotonic()
            elif time.monotonic() - moved > stall_s:
                report(f"  no progress for {stall_s:.0f} s: giving up")
                return False
            if time.monotonic() - last >= report_period_s:
                last = time.monotonic()
                report(f"  {last - t0:5.0f} s wall: progress " + " ".join(f"{p:5.1f}%" for p in progress))
        return False
    finally:
        rclpy.try_shutdown()

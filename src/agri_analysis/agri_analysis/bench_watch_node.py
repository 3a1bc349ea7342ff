"""A watcher node for the paper bench: waits until every drone's mission status says
LANDED (or the whole reference flown), printing progress; gives up after a wall timeout."""

from __future__ import annotations

import time
from collections.abc import Callable

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy

from agri_common.types import Phase
from agri_msgs.msg import MissionStatus

_DONE_PHASES = (int(Phase.LANDED),)


def wait_for_mission_end(
    n_drones: int, timeout_s: float, alive: Callable[[], bool], report: Callable[[str], None],
    report_period_s: float = 10.0,
) -> bool:
    """True when every drone reported LANDED, False on timeout or when ``alive()`` turns False."""
    rclpy.init()
    try:
        node = rclpy.create_node("bench_watch")
        phase = [-1] * n_drones
        progress = [0.0] * n_drones

        def on_status(i: int, msg: MissionStatus) -> None:
            phase[i] = int(msg.phase)
            progress[i] = float(msg.progress_pct)

        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        for i in range(n_drones):
            node.create_subscription(MissionStatus, f"/drone_{i}/mission_status",
                                     lambda m, i=i: on_status(i, m), qos)
        ex = SingleThreadedExecutor()
        ex.add_node(node)
        t0 = time.monotonic()
        last = t0
        while time.monotonic() - t0 < timeout_s and alive():
            ex.spin_once(timeout_sec=0.2)
            if all(p in _DONE_PHASES for p in phase):
                return True
            if time.monotonic() - last >= report_period_s:
                last = time.monotonic()
                report(f"  {last - t0:5.0f} s wall: progress " + " ".join(f"{p:5.1f}%" for p in progress))
        return False
    finally:
        rclpy.try_shutdown()

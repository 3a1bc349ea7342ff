"""mission_node reads sim time from the status stamps (no /clock) and ends a time-limited
run at the first status past the limit, with a real-time factor from first to last status."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest
import rclpy

from agri_bringup.mission_node import MissionNode
from agri_msgs.msg import MissionStatus


@pytest.fixture
def node(mission_node: Callable[..., MissionNode], tmp_path: Path) -> MissionNode:
    return mission_node("n_drones:=2", f"summary_file:={tmp_path / 's.json'}", "max_sim_time_s:=3.0",
                        "use_sim_time:=false")


def status(drone_id: int, t_s: float, phase: int = MissionStatus.PHASE_SPRAY) -> MissionStatus:
    m = MissionStatus(drone_id=drone_id, phase=phase, progress_pct=10.0)
    m.header.stamp.sec, m.header.stamp.nanosec = int(t_s), round((t_s % 1.0) * 1e9)
    return m


def test_sim_time_follows_the_status_stamps_and_the_limit_ends_the_run(node: MissionNode, tmp_path: Path) -> None:
    node._on_status(0, status(0, 0.0, MissionStatus.PHASE_IDLE))  # waiting for the plan: sim time 0
    assert node._sim_s() == 0.0
    assert node._first is None
    node._on_status(0, status(0, 0.5))
    node._on_status(1, status(1, 0.5))
    assert node._sim_s() == 0.5
    first = node._first
    assert first is not None
    assert first[0] == 0.5
    node._on_status(1, status(1, 0.25))  # an older stamp never moves sim time back
    assert node._sim_s() == 0.5
    node._on_status(0, status(0, 2.0))
    assert node.exit_code is None
    node._on_status(0, status(0, 3.0))  # the limit: the run ends at this status
    assert node.exit_code == 0
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["outcome"] == "time_limit"
    assert summary["sim_time_s"] == 3.0
    assert summary["flight_start_sim_s"] == 0.5
    wall = summary["end_monotonic_s"] - summary["flight_start_monotonic_s"]
    assert wall > 0.0
    assert summary["rtf"] == pytest.approx((3.0 - 0.5) / wall)


def test_wall_clock_statuses_count_mission_time_from_the_first(tmp_path: Path) -> None:
    """MAVLink backends: the controllers stamp statuses with wall time (~1.8e9 s since 1970)."""
    rclpy.init(args=["--ros-args", "-p", "n_drones:=1", "-p", f"summary_file:={tmp_path / 'w.json'}",
                     "-p", "max_sim_time_s:=30.0", "-p", "status_clock:=wall"])
    try:
        n = MissionNode()
        try:
            epoch = 1_797_500_000.25
            n._on_status(0, status(0, epoch, MissionStatus.PHASE_IDLE))
            assert n._sim_s() == 0.0
            n._on_status(0, status(0, epoch + 12.5))
            assert n._sim_s() == pytest.approx(12.5)
            n._on_status(0, status(0, epoch + 30.0))
            summary = json.loads((tmp_path / "w.json").read_text())
            assert summary["clock"] == "wall"
            assert summary["sim_time_s"] == pytest.approx(30.0)
            assert summary["outcome"] == "time_limit"
        finally:
            n.destroy_node()
    finally:
        rclpy.try_shutdown()


def test_unknown_status_clock_is_refused() -> None:
    from agri_bringup.errors import MissionConfigError

    rclpy.init(args=["--ros-args", "-p", "status_clock:=gps"])
    try:
        with pytest.raises(MissionConfigError, match="status_clock"):
            MissionNode()
    finally:
        rclpy.try_shutdown()

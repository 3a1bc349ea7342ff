"""Viewer messages: field markers and the leader path."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from agri_common.field import load_field
from agri_planner.planner import plan_leader
from agri_planner.viz import PATH_STRIDE, field_markers, path_msg

CONFIG = Path(__file__).resolve().parents[1] / "config"


def test_field_markers_hold_boundary_obstacles_and_keepouts() -> None:
    from visualization_msgs.msg import Marker

    fld = load_field(CONFIG / "paper_sim_field.yaml")
    markers = field_markers(fld, "map").markers
    assert markers[0].action == Marker.DELETEALL
    assert len(markers) == 2 + 2 * len(fld.obstacles)
    cylinders = [m for m in markers if m.type == Marker.CYLINDER]
    assert sorted(m.scale.x for m in cylinders) == pytest.approx([6.0, 10.0, 15.0])
    rings = [m for m in markers if m.ns == "keepouts"]
    tower = next(r for r, ob in zip(rings, fld.obstacles, strict=True) if ob.name == "water_tower")
    assert all(math.hypot(p.x - 60, p.y - 57) == pytest.approx(8.5) for p in tower.points)
    assert all(m.header.frame_id == "map" for m in markers)


def test_path_follows_the_trajectory_with_its_heading() -> None:
    plan = plan_leader(load_field(CONFIG / "paper_field_test.yaml"))
    traj = plan.trajectory
    msg = path_msg(traj, "map")
    assert len(msg.poses) == math.ceil(traj.n / PATH_STRIDE) + (0 if (traj.n - 1) % PATH_STRIDE == 0 else 1)
    last = msg.poses[-1].pose
    assert (last.position.x, last.position.y) == pytest.approx(tuple(traj.position_m[-1, :2]))
    for k in (0, len(msg.poses) // 3):
        q = msg.poses[k].pose.orientation
        yaw = 2 * math.atan2(q.z, q.w)
        assert math.cos(yaw - traj.yaw_rad[k * PATH_STRIDE]) == pytest.approx(1.0)

"""The plan file written by ``./agri plan`` (JSON) and its reader.

Schema (version 1)::

    {"format": "agri-plan", "version": 1,
     "field": {"name", "source", "area_m2", "keepout_margin_m",
               "boundary_m": [[x, y], ...], "obstacles": [{"name", "center_m", "radius_m", "keepout_radius_m"}]},
     "plan": {"method", "planning_time_s", "path_length_m", "duration_s", "max_curvature_1pm",
              "keepout_entries", "min_clearance_m", "reached", "n_passes", "pass_angle_rad", "swath_m",
              "skipped_targets"},
     "trajectory": {"drone_id", "plan_id", "t_s": [...], "position_m": [[x, y, z], ...],
                    "velocity_mps", "acceleration_mps2", "yaw_rad", "yaw_rate_radps",
                    "spray": [bool, ...], "phase": [int, ...]}}

Frames: local ENU (m), as everywhere in ROS.
"""

from __future__ import annotations

import json
import math
from typing import Any

from agri_common.field import Field
from agri_common.trajectory import Trajectory
from agri_planner.errors import PlannerError
from agri_planner.planner import Plan

FORMAT = "agri-plan"
VERSION = 1


def _finite_or_none(x: float) -> float | None:
    return x if math.isfinite(x) else None


def plan_summary(plan: Plan) -> dict[str, Any]:
    """Figures of a plan (the ``plan`` object of the file and the benchmark entries)."""
    return {
        "method": plan.method.value,
        "planning_time_s": plan.planning_time_s,
        "path_length_m": plan.path_length_m,
        "duration_s": plan.trajectory.duration_s,
        "max_curvature_1pm": plan.max_curvature_1pm,
        "keepout_entries": plan.keepout_entries,
        "min_clearance_m": _finite_or_none(plan.min_clearance_m),
        "reached": True,
        "n_passes": plan.route.n_passes,
        "pass_angle_rad": plan.route.pass_angle_rad,
        "swath_m": plan.route.swath_m,
        "skipped_targets": plan.skipped_targets,
    }


def trajectory_to_dict(traj: Trajectory) -> dict[str, Any]:
    """A trajectory as JSON-ready lists."""
    return {
        "drone_id": int(traj.drone_id),
        "plan_id": int(traj.plan_id),
        "t_s": traj.t_s.tolist(),
        "position_m": traj.position_m.tolist(),
        "velocity_mps": traj.velocity_mps.tolist(),
        "acceleration_mps2": traj.acceleration_mps2.tolist(),
        "yaw_rad": traj.yaw_rad.tolist(),
        "yaw_rate_radps": traj.yaw_rate_radps.tolist(),
        "spray": traj.spray.tolist(),
        "phase": traj.phase.tolist(),
    }


def trajectory_from_dict(data: Any, source: str = "<memory>") -> Trajectory:
    """Inverse of :func:`trajectory_to_dict` (raises PlannerError when malformed)."""
    try:
        return Trajectory(
            t_s=data["t_s"], position_m=data["position_m"], velocity_mps=data["velocity_mps"],
            acceleration_mps2=data["acceleration_mps2"], yaw_rad=data["yaw_rad"],
            yaw_rate_radps=data["yaw_rate_radps"], spray=data["spray"], phase=data["phase"],
            drone_id=int(data["drone_id"]), plan_id=int(data["plan_id"]),
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise PlannerError(f"{source}: malformed trajectory ({exc})") from exc


def field_to_dict(fld: Field) -> dict[str, Any]:
    """The field as JSON-ready lists (local ENU m)."""
    return {
        "name": fld.name,
        "source": fld.source,
        "area_m2": fld.area_m2,
        "keepout_margin_m": fld.keepout_margin_m,
        "boundary_m": [list(c) for c in list(fld.boundary.exterior.coords)[:-1]],
        "obstacles": [
            {"name": ob.name, "center_m": list(ob.center_m), "radius_m": ob.radius_m,
             "keepout_radius_m": fld.keepout_radius_m(ob)}
            for ob in fld.obstacles
        ],
    }


def plan_to_json(fld: Field, plan: Plan) -> str:
    """The whole plan file as text."""
    doc = {
        "format": FORMAT, "version": VERSION, "field": field_to_dict(fld),
        "plan": plan_summary(plan), "trajectory": trajectory_to_dict(plan.trajectory),
    }
    return json.dumps(doc, separators=(",", ":")) + "\n"


def read_plan_trajectory(text: str, source: str = "<memory>") -> Trajectory:
    """The leader trajectory of a plan file's text."""
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise PlannerError(f"{source}: not valid JSON ({exc.msg} at line {exc.lineno})") from exc
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise PlannerError(f"{source}: not an {FORMAT} file")
    return trajectory_from_dict(doc.get("trajectory"), source)

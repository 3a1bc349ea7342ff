"""PNG of a leader plan: field, obstacles (R0), keep-outs (R0 + margin), the turn
margin, and the path (spray on / turns), with the formation swath of the passes."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Circle
from matplotlib.patches import Polygon as PolygonPatch
from shapely.geometry import LineString

from agri_common.field import Field
from agri_common.types import Phase
from agri_planner.planner import Plan
from agri_planner.route import LegKind


def plot_plan(fld: Field, plan: Plan, path: Path, turn_margin_m: float) -> None:
    """Draw ``plan`` over ``fld`` into the PNG ``path``."""
    fig, ax = plt.subplots(figsize=(10, 7), dpi=110)
    try:
        margin = fld.boundary.buffer(turn_margin_m)
        mx, my = margin.exterior.xy
        ax.plot(mx, my, ls=":", color="0.5", lw=1, label=f"field + turn margin ({turn_margin_m:g} m)")
        ax.add_patch(PolygonPatch(np.asarray(fld.boundary.exterior.coords), closed=True, facecolor="#e8f3df",
                                  edgecolor="#3a7d2c", lw=1.5, label="field"))
        traj = plan.trajectory
        xy = traj.position_m[:, :2]
        swath = plan.route.swath_m
        spray = traj.phase == Phase.SPRAY
        for ob in fld.obstacles:
            ax.add_patch(Circle(ob.center_m, ob.radius_m, color="#8b5a2b", alpha=0.85))
            ax.add_patch(Circle(ob.center_m, fld.keepout_radius_m(ob), fill=False, ls="--", color="#c0392b"))
            ax.annotate(ob.name, ob.center_m, ha="center", va="center", fontsize=7, color="white")
        ax.plot([], [], ls="--", color="#c0392b", label=f"keep-out (R0 + {fld.keepout_margin_m:g} m)")
        tg = plan.route.targets_xy_m
        for k, kind in enumerate(plan.route.leg_kinds):
            if kind is LegKind.PASS:
                strip = LineString([tg[k], tg[k + 1]]).buffer(swath / 2, cap_style="flat")  # one leg of a pass
                ax.add_patch(PolygonPatch(np.asarray(strip.exterior.coords), closed=True, facecolor="#1f77b4",
                                          alpha=0.18, edgecolor="none"))
        ax.plot([], [], lw=8, color="#1f77b4", alpha=0.25, label=f"formation swath ({swath:g} m)")
        ax.plot(xy[:, 0], np.where(spray, xy[:, 1], np.nan), color="#1f77b4", lw=1.8, label="leader, spray on")
        ax.plot(xy[:, 0], np.where(~spray, xy[:, 1], np.nan), color="#ff7f0e", lw=1.4, label="leader, turn")
        ax.plot(*xy[0], marker="o", color="k", label="start")
        ax.plot(*xy[-1], marker="s", color="k", label="end")
        ax.set_aspect("equal")
        ax.set_xlabel("x east (m)")
        ax.set_ylabel("y north (m)")
        ax.set_title(
            f"{fld.name}: {plan.method.value}, {plan.path_length_m:.0f} m, {traj.duration_s:.0f} s, "
            f"{plan.keepout_entries} keep-out entries, planned in {plan.planning_time_s * 1e3:.1f} ms"
        )
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
        ax.grid(True, lw=0.3)
        fig.tight_layout()
        fig.savefig(path)
    finally:
        plt.close(fig)

"""PNG plots of a mission report (matplotlib, Agg backend, no display needed).

- ``paths.png``: each drone's ground track over the field boundary, obstacles (R0,
  filled) and keep-outs (dashed), spraying samples drawn solid, the rest thin.
- ``coverage.png``: the coverage raster, 0 / 1 / >= 2 passes, inside the field.
- ``tracking_error.png``: tracking error over time, one line per drone.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import ListedColormap
from matplotlib.patches import Circle, Patch
from matplotlib.patches import Polygon as MplPolygon

from agri_analysis.report import ReportData
from agri_common.field import Field


def _draw_field(ax: Axes, fld: Field) -> None:
    ax.add_patch(MplPolygon(np.asarray(fld.boundary.exterior.coords), closed=True, fill=False, lw=1.5,
                            ec="black", label="field"))
    for zone in fld.no_spray_zones:
        ax.add_patch(MplPolygon(np.asarray(zone.exterior.coords), closed=True, fc="orange", alpha=0.3))
    for ob in fld.obstacles:
        ax.add_patch(Circle(ob.center_m, ob.radius_m, fc="dimgray", ec="black"))
        ax.add_patch(Circle(ob.center_m, fld.keepout_radius_m(ob), fill=False, ec="red", ls="--"))
    ax.set_aspect("equal")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")


def plot_paths(data: ReportData, path: Path) -> None:
    """Ground tracks over the field."""
    fig, ax = plt.subplots(figsize=(10, 6.5))
    _draw_field(ax, data.mission.field)
    for d in data.mission.drones:
        xy = d.position_m[:, :2]
        (line,) = ax.plot(xy[:, 0], xy[:, 1], lw=0.6, alpha=0.6)
        spray = np.where(d.spraying, xy[:, 1], np.nan)
        ax.plot(xy[:, 0], spray, lw=2.0, color=line.get_color(), label=f"drone {d.drone_id}")
    ax.plot([], [], color="red", ls="--", label="keep-out")
    ax.autoscale_view()
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title("Flown paths (thick: spraying)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_coverage(data: ReportData, path: Path) -> None:
    """Coverage map: 0, 1 and >= 2 passes over the sprayable field; obstacles grey."""
    g = data.grid
    levels = np.minimum(data.counts, 2).astype(np.float64)
    levels[~g.in_field] = np.nan
    levels[g.excluded & g.in_field] = 3
    cmap = ListedColormap(["#d62728", "#2ca02c", "#1f77b4", "#7f7f7f"])
    ny, nx = g.shape
    extent = (g.x0_m, g.x0_m + nx * g.resolution_m, g.y0_m, g.y0_m + ny * g.resolution_m)
    fig, ax = plt.subplots(figsize=(10, 6.5))
    ax.imshow(levels, origin="lower", extent=extent, cmap=cmap, vmin=-0.5, vmax=3.5, interpolation="nearest")
    _draw_field(ax, data.mission.field)
    r = data.report
    ax.legend(handles=[
        Patch(color="#d62728", label=f"0 (under) {r.under_spray_m2:.1f} m²"),
        Patch(color="#2ca02c", label="1"),
        Patch(color="#1f77b4", label=f">=2 (over) {r.over_spray_m2:.1f} m²"),
        Patch(color="#7f7f7f", label="excluded (obstacle)"),
    ], loc="upper right", fontsize=8)
    ax.set_title(f"Coverage: under {r.under_spray_pct:.2f} %, over {r.over_spray_pct:.2f} % of the field")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


WALL_EPOCH_S = 1e8
"""State times beyond this (~3 years after 1970) are wall-clock stamps, not sim time from 0."""


def plot_tracking_error(data: ReportData, path: Path) -> None:
    """Tracking error over time per drone (take-off and landing excluded)."""
    fig, ax = plt.subplots(figsize=(10, 4.5))
    t0 = min((float(d.t_s[0]) for d in data.mission.drones if d.n), default=0.0)
    wall = t0 > WALL_EPOCH_S  # MAVLink backends stamp with wall time: plot from the first state
    origin = t0 if wall else 0.0
    for d, e in zip(data.mission.drones, data.errors, strict=True):
        ax.plot(e.t_s - origin, e.error_m, lw=0.8, label=f"drone {d.drone_id} (max {e.max_m:.3f} m)")
    ax.set_xlabel("time since the first state (s)" if wall else "sim time (s)")
    ax.set_ylabel("tracking error (m)")
    ax.set_title("Tracking error |p - p_ref| (take-off and landing excluded)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_plots(data: ReportData, out_dir: Path) -> list[Path]:
    """Write the three PNGs; returns their paths."""
    paths = [out_dir / "paths.png", out_dir / "coverage.png", out_dir / "tracking_error.png"]
    plot_paths(data, paths[0])
    plot_coverage(data, paths[1])
    plot_tracking_error(data, paths[2])
    return paths

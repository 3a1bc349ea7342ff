"""``./agri bench coverage-bound --json OUT``: the least over- and under-spray any plan can reach.

Computes :func:`agri_analysis.coverage_bound.coverage_bound` on a field (default: the paper's
simulation field). Writes::

    {"field", "field_area_m2", "lanes", "clear_lanes", "hard_area_m2", "hard_area_pct",
     "regions": [{"nearest_obstacle", "area_m2", "cost_min_m2", "cost_median_m2",
                  "cost_max_m2", "centroid_m"}],
     "target_pct", "target_m2",
     "over_min_at_target_under_m2" / "_pct": the least over-spray with under-spray <= target,
     "under_min_at_target_over_m2" / "_pct": the least under-spray with over-spray <= target,
     "target_reachable": whether the bound leaves room for both targets at once,
     "curve": {"under_m2": [...], "over_min_m2": [...]}, "compute_s"}

With ``--png DIR`` it also draws ``coverage_bound.png``: the hard cells, coloured by what
spraying them costs, over the field, the keep-outs and the lanes, clear ones solid.

Bad input (a missing or malformed field file) exits 2 with one line. The JSON is written
whole or not at all.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agri_analysis.coverage_bound import CoverageBound, coverage_bound
from agri_common.errors import AgriError
from agri_common.field import Field, load_field
from agri_common.launch import WORKSPACE_ROOT

DEFAULT_FIELD = WORKSPACE_ROOT / "src" / "agri_planner" / "config" / "paper_sim_field.yaml"
DEFAULT_TARGET_PCT = 0.05
"""#4's planned over- and under-spray target (% of the field, each)."""


def summary(fld: Field, bound: CoverageBound, target_pct: float, compute_s: float) -> dict[str, Any]:
    """The JSON document (see the module docstring)."""
    area = bound.field_area_m2
    target_m2 = target_pct / 100.0 * area
    over_min = bound.over_min_at(target_m2)
    under_min = bound.under_min_at(target_m2)
    every = max(1, bound.under_budget_m2.size // 200)
    return {
        "field": fld.source, "field_area_m2": area,
        "lanes": len(bound.lanes), "clear_lanes": sum(ln.clear for ln in bound.lanes),
        "hard_area_m2": bound.hard_area_m2, "hard_area_pct": 100.0 * bound.hard_area_m2 / area,
        "regions": [{"nearest_obstacle": r.nearest_obstacle, "area_m2": r.area_m2,
                     "cost_min_m2": float(r.costs_m2[0]), "cost_median_m2": float(np.median(r.costs_m2)),
                     "cost_max_m2": float(r.costs_m2[-1]), "centroid_m": list(r.centroid_m)}
                    for r in bound.regions],
        "target_pct": target_pct, "target_m2": target_m2,
        "over_min_at_target_under_m2": over_min, "over_min_at_target_under_pct": 100.0 * over_min / area,
        "under_min_at_target_over_m2": under_min, "under_min_at_target_over_pct": 100.0 * under_min / area,
        "target_reachable": bool(over_min <= target_m2 + 1e-9),
        "curve": {"under_m2": bound.under_budget_m2[::every].round(4).tolist(),
                  "over_min_m2": bound.over_min_m2[::every].round(4).tolist()},
        "compute_s": compute_s,
    }


def _draw(ax: Any, fld: Field, bound: CoverageBound) -> Any:
    from matplotlib.patches import Circle
    from matplotlib.patches import Polygon as MplPolygon

    g = bound.grid
    ny, nx = g.shape
    ax.add_patch(MplPolygon(np.asarray(fld.boundary.exterior.coords), closed=True, fill=False, lw=1.2))
    for ln in bound.lanes:
        ax.plot([ln.start_m[0], ln.end_m[0]], [ln.start_m[1], ln.end_m[1]],
                "-" if ln.clear else ":", color="tab:green" if ln.clear else "tab:orange", lw=0.8)
    for ob in fld.obstacles:
        ax.add_patch(Circle(ob.center_m, ob.radius_m, fc="dimgray", ec="black"))
        ax.add_patch(Circle(ob.center_m, fld.keepout_radius_m(ob), fill=False, ec="red", ls="--"))
    ax.set_aspect("equal")
    if not np.any(bound.hard):
        return None
    extent = (g.x0_m, g.x0_m + nx * g.resolution_m, g.y0_m, g.y0_m + ny * g.resolution_m)
    return ax.imshow(np.ma.masked_invalid(bound.hard_cost_m2), origin="lower", extent=extent, cmap="plasma",
                     vmin=0.0, vmax=float(np.nanmax(bound.hard_cost_m2)), interpolation="nearest", zorder=3)


def plot_bound(fld: Field, bound: CoverageBound, path: Path) -> None:
    """``coverage_bound.png``: the whole field on top, each hard region zoomed below, the hard
    cells coloured by their cost, the keep-outs dashed, the lanes clear (solid) and blocked (dotted)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = max(1, len(bound.regions))
    fig = plt.figure(figsize=(max(10.0, 3.2 * n), 9.5))
    gs = fig.add_gridspec(2, n, height_ratios=[1.6, 1.0])
    top = fig.add_subplot(gs[0, :])
    sc = _draw(top, fld, bound)
    top.set_xlabel("x east (m)")
    top.set_ylabel("y north (m)")
    top.set_title(f"{fld.name}: {bound.hard_area_m2:.1f} m$^2$ of ground no disc reaches without spraying a clear "
                  "lane's swath (clear lanes solid, blocked dotted)", fontsize=9)
    for k, r in enumerate(bound.regions):
        ax = fig.add_subplot(gs[1, k])
        _draw(ax, fld, bound)
        cx, cy = r.centroid_m
        ax.set_xlim(cx - 9.0, cx + 9.0)
        ax.set_ylim(cy - 6.0, cy + 6.0)
        cost = f"{r.costs_m2[0]:.1f}-{r.costs_m2[-1]:.1f}"
        ax.set_title(f"{r.nearest_obstacle}: {r.area_m2:.1f} m$^2$, cost {cost} m$^2$", fontsize=8)
        ax.tick_params(labelsize=7)
    if sc is not None:
        fig.colorbar(sc, ax=top, shrink=0.8, label="least over-spray of a disc covering the cell (m$^2$)")
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def _write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry; returns the exit status."""
    ap = argparse.ArgumentParser(prog="agri bench coverage-bound", description=__doc__.splitlines()[0])
    ap.add_argument("--json", required=True, type=Path, help="output JSON file")
    ap.add_argument("--field", type=Path, default=DEFAULT_FIELD, help="field file (default: the paper's sim field)")
    ap.add_argument("--drones", type=int, default=5, help="drones abreast (default 5)")
    ap.add_argument("--spray-radius-m", type=float, default=3.0, help="spray disc radius (m, default 3)")
    ap.add_argument("--target-pct", type=float, default=DEFAULT_TARGET_PCT, help="target, %% of the field")
    ap.add_argument("--png", type=Path, default=None, help="directory for coverage_bound.png")
    args = ap.parse_args(argv)
    try:
        fld = load_field(args.field)
        t0 = time.perf_counter()
        bound = coverage_bound(fld, args.drones, args.spray_radius_m)
        result = summary(fld, bound, args.target_pct, time.perf_counter() - t0)
        if args.png is not None:
            args.png.mkdir(parents=True, exist_ok=True)
            plot_bound(fld, bound, args.png / "coverage_bound.png")
        _write_atomic(args.json, json.dumps(result, indent=2) + "\n")
    except (AgriError, OSError) as exc:
        print(f"agri bench coverage-bound: {exc}", file=sys.stderr)
        return 2
    print(f"{fld.name}: hard ground {result['hard_area_m2']:.2f} m^2; with under-spray <= {result['target_m2']:.2f} "
          f"m^2 over-spray >= {result['over_min_at_target_under_m2']:.2f} m^2 "
          f"({result['over_min_at_target_under_pct']:.3f} %); with over-spray <= target under-spray >= "
          f"{result['under_min_at_target_over_m2']:.2f} m^2 ({result['under_min_at_target_over_pct']:.3f} %); "
          f"target {'within' if result['target_reachable'] else 'beyond'} reach; wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

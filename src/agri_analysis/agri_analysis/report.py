"""The mission report: per-drone and fleet metrics computed from a bag alone.

Spray model (that of :mod:`agri_common.coverage`, the one coverage module): while
its valve is open (``DroneState.spraying``) each drone sprays a disc of radius
``spray_radius_m`` (3 m) around its ground projection, rasterised at
``resolution_m`` (0.1 m). A cell no footprint covered is under-sprayed; a cell
covered by two or more distinct passes (two drones, or one drone in two separate
valve-on runs) is over-sprayed. Cells over obstacles (within R0) and in no-spray
zones count as neither. Percentages are of the whole field area (the paper's
convention). Sprayed cells outside the boundary are ``spray_outside_m2``.

See :mod:`agri_analysis.metrics` for tracking error, separation, clearance,
keep-out entries and operation time.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from agri_analysis.metrics import (
    TrackingError,
    keepout_entries,
    min_keepout_clearance_m,
    min_separation,
    operation_interval_s,
    spray_outside_samples,
    tracking_error,
)
from agri_analysis.mission_data import MissionData
from agri_common.coverage import (
    DEFAULT_RESOLUTION_M,
    DEFAULT_SPRAY_RADIUS_M,
    CoverageGrid,
    SprayTrack,
    coverage_counts,
    coverage_stats,
    make_grid,
)
from agri_common.types import IntArray


@dataclass(frozen=True)
class DroneReport:
    """Metrics of one drone."""

    drone_id: int
    state_samples: int
    tracked_samples: int
    max_tracking_error_m: float
    rms_tracking_error_m: float
    operation_time_s: float
    min_keepout_clearance_m: float
    min_obstacle_clearance_m: float
    keepout_entries: int
    spray_outside_samples: int


@dataclass(frozen=True)
class MissionReport:
    """Fleet metrics (the Table 2 columns first) and per-drone metrics."""

    bag: str
    field_area_m2: float
    sprayable_area_m2: float
    spray_radius_m: float
    resolution_m: float
    max_tracking_error_m: float
    rms_tracking_error_m: float
    over_spray_m2: float
    over_spray_pct: float
    under_spray_m2: float
    under_spray_pct: float
    spray_outside_m2: float
    operation_time_s: float
    planning_time_s: float
    planning_method: str
    keepout_entries: int
    min_separation_m: float
    min_separation_pair: tuple[int, int]
    min_keepout_clearance_m: float
    min_obstacle_clearance_m: float
    drones: tuple[DroneReport, ...]
    notes: tuple[str, ...] = ()
    """What the numbers above cannot show: drones without a reference, or never tracked."""

    def to_json(self) -> str:
        """JSON text; non-finite numbers become null."""
        return json.dumps(_finite(asdict(self)), indent=2)


def _finite(v: object) -> object:
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_finite(x) for x in v]
    return v


@dataclass(frozen=True)
class ReportData:
    """A report with the arrays its plots need."""

    report: MissionReport
    mission: MissionData
    grid: CoverageGrid
    counts: IntArray
    errors: tuple[TrackingError, ...]


def build_report(
    mission: MissionData,
    spray_radius_m: float = DEFAULT_SPRAY_RADIUS_M,
    resolution_m: float = DEFAULT_RESOLUTION_M,
) -> ReportData:
    """Compute every metric of the report from a mission."""
    fld = mission.field
    errors = tuple(tracking_error(d, r) for d, r in zip(mission.drones, mission.references, strict=True))
    grid = make_grid(fld, resolution_m)
    tracks = [SprayTrack(d.drone_id, d.position_m, d.spraying, spray_radius_m) for d in mission.drones]
    counts = coverage_counts(grid, tracks)
    cov = coverage_stats(grid, counts)
    margin = fld.keepout_margin_m
    drones = []
    intervals = []
    for d, refs, e in zip(mission.drones, mission.references, errors, strict=True):
        start, end = operation_interval_s(d, refs)
        intervals.append((start, end))
        clearance = min_keepout_clearance_m(fld, d)
        drones.append(DroneReport(
            drone_id=d.drone_id, state_samples=d.n, tracked_samples=int(np.count_nonzero(e.valid)),
            max_tracking_error_m=e.max_m, rms_tracking_error_m=e.rms_m, operation_time_s=end - start,
            min_keepout_clearance_m=clearance, min_obstacle_clearance_m=clearance + margin,
            keepout_entries=keepout_entries(fld, d), spray_outside_samples=spray_outside_samples(fld, d),
        ))
    notes = []
    for d, refs, rep in zip(mission.drones, mission.references, drones, strict=True):
        if not refs:
            notes.append(f"drone {d.drone_id}: {d.n} states but no reference flown in the bag "
                         "(none recorded, or never answered): its tracking error is n/a and not in the fleet's")
        elif rep.tracked_samples == 0:
            notes.append(f"drone {d.drone_id}: no state inside its reference's tracked phases: tracking error n/a")
    all_err = np.concatenate([e.error_m[e.valid] for e in errors]) if errors else np.zeros(0)
    sep = min_separation(mission.drones)
    plan = mission.plans[-1] if mission.plans else None
    clear = min((x.min_keepout_clearance_m for x in drones), default=float("inf"))
    report = MissionReport(
        bag=str(mission.source), field_area_m2=cov.field_area_m2, sprayable_area_m2=cov.sprayable_area_m2,
        spray_radius_m=spray_radius_m, resolution_m=resolution_m,
        max_tracking_error_m=float(all_err.max()) if all_err.size else float("nan"),
        rms_tracking_error_m=float(np.sqrt(np.mean(all_err**2))) if all_err.size else float("nan"),
        over_spray_m2=cov.over_spray_m2, over_spray_pct=cov.over_spray_pct,
        under_spray_m2=cov.under_spray_m2, under_spray_pct=cov.under_spray_pct, spray_outside_m2=cov.outside_m2,
        operation_time_s=max(e for _, e in intervals) - min(s for s, _ in intervals),
        planning_time_s=plan.planning_time_s if plan else float("nan"),
        planning_method=plan.method if plan else "",
        keepout_entries=sum(x.keepout_entries for x in drones),
        min_separation_m=sep.min_m, min_separation_pair=(sep.drone_a, sep.drone_b),
        min_keepout_clearance_m=clear, min_obstacle_clearance_m=clear + margin, drones=tuple(drones),
        notes=tuple(notes),
    )
    return ReportData(report, mission, grid, counts, errors)


def _fmt(v: float, digits: int = 3) -> str:
    return f"{v:.{digits}f}" if math.isfinite(v) else "n/a"


def report_markdown(r: MissionReport) -> str:
    """The report as Markdown (fleet table, per-drone table, spray model)."""
    lines = [
        f"# Mission report: `{r.bag}`", "",
        "| metric | value |", "|---|---|",
        f"| max tracking error (m) | {_fmt(r.max_tracking_error_m)} |",
        f"| RMS tracking error (m) | {_fmt(r.rms_tracking_error_m)} |",
        f"| over-spray (m² / %) | {_fmt(r.over_spray_m2, 1)} / {_fmt(r.over_spray_pct, 2)} |",
        f"| under-spray (m² / %) | {_fmt(r.under_spray_m2, 1)} / {_fmt(r.under_spray_pct, 2)} |",
        f"| spray outside the field (m²) | {_fmt(r.spray_outside_m2, 1)} |",
        f"| operation time (s) | {_fmt(r.operation_time_s, 1)} |",
        f"| planning time (s) | {_fmt(r.planning_time_s)} ({r.planning_method or 'no plan_info'}) |",
        f"| keep-out entries | {r.keepout_entries} |",
        f"| min separation (m) | {_fmt(r.min_separation_m)} (drones {r.min_separation_pair[0]}, "
        f"{r.min_separation_pair[1]}) |",
        f"| min keep-out clearance (m) | {_fmt(r.min_keepout_clearance_m)} |",
        f"| min obstacle clearance (m) | {_fmt(r.min_obstacle_clearance_m)} |",
        "", "## Per drone", "",
        "| drone | max err (m) | RMS err (m) | op. time (s) | min keep-out clearance (m) | keep-out entries "
        "| spraying outside (samples) |",
        "|---|---|---|---|---|---|---|",
    ]
    lines += [
        f"| {d.drone_id} | {_fmt(d.max_tracking_error_m)} | {_fmt(d.rms_tracking_error_m)} | "
        f"{_fmt(d.operation_time_s, 1)} | {_fmt(d.min_keepout_clearance_m)} | {d.keepout_entries} | "
        f"{d.spray_outside_samples} |"
        for d in r.drones
    ]
    if r.notes:
        lines += ["", "## Notes", "", *(f"- {n}" for n in r.notes)]
    lines += [
        "", "## Spray model", "",
        f"While its valve is open each drone sprays a disc of radius {r.spray_radius_m} m around its ground "
        f"projection, rasterised at {r.resolution_m} m. Under-sprayed: no footprint covered the cell. "
        "Over-sprayed: two or more distinct passes (two drones, or one drone in two valve-on runs) covered it. "
        "Cells over obstacles and in no-spray zones count as neither. Percentages are of the whole field "
        f"area ({_fmt(r.field_area_m2, 1)} m²). Tracking error excludes take-off and landing.",
        "",
    ]
    return "\n".join(lines)


def write_report(data: ReportData, out_dir: Path) -> list[Path]:
    """Write report.json, report.md and the plots into ``out_dir``; returns the paths.

    Everything is written into a temporary directory beside ``out_dir`` first and moved in only once
    the last plot is saved: a failing plot leaves nothing behind."""
    import os
    import tempfile

    from agri_analysis.plots import write_plots

    out_dir.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=out_dir.parent, prefix=f".{out_dir.name}-") as tmp:
        staged = Path(tmp)
        (staged / "report.json").write_text(data.report.to_json() + "\n", encoding="utf-8")
        (staged / "report.md").write_text(report_markdown(data.report), encoding="utf-8")
        names = ["report.json", "report.md", *(p.name for p in write_plots(data, staged))]
        out_dir.mkdir(exist_ok=True)
        for name in names:
            os.replace(staged / name, out_dir / name)
    return [out_dir / name for name in names]

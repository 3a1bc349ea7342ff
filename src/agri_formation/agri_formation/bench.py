"""``./agri bench formation --json OUT``: fan-out time and plan quality on the paper's field.

Plans the leader on the paper's simulation field with the planner's core
(:func:`agri_planner.planner.plan_leader`, improved APF), fans it out ``--runs``
times (after one warm-up) and writes::

    {"fanout_median_ms", "fanout_max_ms", "fanout_cpu_median_ms", "runs", "n_samples", "duration_s",
     "mission_duration_s" (take-off to touchdown), "phase_duration_s": {phase: s},
     "min_clearance_m", "min_separation_m", "path_length_m": [per drone],
     "planned_over_spray_pct", "planned_under_spray_pct", "planned_over_spray_m2",
     "planned_under_spray_m2", "outside_spray_m2", "coverage_ms", "deformed": [per drone],
     "max_speed_mps": [per drone], "max_accel_mps2": [per drone],
     "desync_separation_1s_m", "desync_separation_2s_m": {phase: closest approach when one drone
     runs up to 1 / 2 s late (agri_formation.desync): what a fleet hold can meet}, "targets": {...},
     "desync_plan": {the plan the MAVLink backends fly (``--desync-tolerance-s``, 1 s, for the
     transit and return; the leader's turns at ``--turn-speed-mps``, 2 m/s, where they head more
     than 48 deg from the passes): "mission_duration_s",
     "fanout_ms" (one run), "desync_separation_1s_m", "planned_over_spray_pct", ...},
     "field_test": {the same keys on the paper's field-test field (three poles)}}

``fanout_*`` (wall clock; ``fanout_cpu_median_ms`` the thread's CPU time, less
sensitive to a loaded machine; ``minor_faults_median`` the fresh memory pages a fan-out
touches) is the core fan-out (detours, time law, mission wrap, spray flags and
section control, checks), not the message conversion. The process keeps freed heap
memory as ``formation_node`` does (:mod:`agri_formation.heap`; ``heap_kept``);
``--default-heap`` leaves glibc's trimming on (then each fan-out faults in ~20 MB afresh). Coverage uses
:mod:`agri_common.coverage` with the 0.1 m raster, the report's spray model.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agri_common.coverage import SprayTrack, coverage_counts, coverage_stats, make_grid
from agri_common.errors import AgriError
from agri_common.field import load_field
from agri_common.types import Phase
from agri_formation.config import FormationConfig, MissionConfig
from agri_formation.desync import desync_separation
from agri_formation.fanout import fan_out
from agri_formation.heap import keep_freed_heap

TARGETS = {"fanout_median_ms": 10.0, "planned_over_spray_pct": 0.05, "planned_under_spray_pct": 0.05,
           "min_separation_m": 4.0, "mission_duration_s": 239.0}


def _field_path(name: str = "paper_sim_field.yaml") -> Path:
    src = Path(__file__).resolve().parents[2] / "agri_planner" / "config" / name
    if src.exists():
        return src
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("agri_planner")) / "config" / name


def _coverage_pct(fld: Any, plan: Any, radius_m: float) -> tuple[float, float]:
    grid = make_grid(fld)
    stats = coverage_stats(grid, coverage_counts(grid, [SprayTrack(t.drone_id, t.position_m, t.spray, radius_m)
                                                        for t in plan.trajectories]))
    return stats.over_spray_pct, stats.under_spray_pct


def desync_plan(fld: Any, desync_tolerance_s: float, turn_speed_mps: float,
                turn_cap_from_deg: float = 48.0) -> dict[str, Any]:
    """The plan for a fleet that can fall out of step (the MAVLink backends): its length, its
    fan-out time (one run) and its closest approaches with one drone 1 s late."""
    from agri_planner.planner import PlannerConfig, plan_leader
    from agri_planner.timelaw import TimeLawConfig

    law = TimeLawConfig(turn_speed_mps=turn_speed_mps, turn_cap_from_deg=turn_cap_from_deg)
    leader = plan_leader(fld, PlannerConfig(time_law=law)).trajectory
    cfg, mission = FormationConfig(), MissionConfig(desync_tolerance_s=desync_tolerance_s)
    fan_out(leader, fld, cfg, mission)  # warm-up
    t0 = time.perf_counter()
    plan = fan_out(leader, fld, cfg, mission)
    fanout_ms = 1e3 * (time.perf_counter() - t0)
    over, under = _coverage_pct(fld, plan, cfg.spray_radius_m)
    worst = desync_separation(np.stack([t.position_m for t in plan.trajectories]), plan.trajectories[0].phase,
                              cfg.dt_s, 1.0)
    return {
        "desync_tolerance_s": desync_tolerance_s, "turn_speed_mps": turn_speed_mps,
        "turn_cap_from_deg": turn_cap_from_deg,
        "mission_duration_s": plan.trajectories[0].duration_s, "fanout_ms": fanout_ms,
        "desync_separation_1s_m": {ph.name.lower(): c.distance_m for ph, c in sorted(worst.items())},
        "min_separation_m": plan.min_separation_m, "min_clearance_m": plan.min_clearance_m,
        "planned_over_spray_pct": over, "planned_under_spray_pct": under,
    }


def run(runs: int, field_path: Path, heap_kept: bool = False) -> dict[str, Any]:
    """The benchmark figures (see the module docstring)."""
    from agri_planner.planner import plan_leader

    fld = load_field(field_path)
    leader = plan_leader(fld).trajectory
    cfg = FormationConfig()
    plan = fan_out(leader, fld, cfg)  # warm-up
    times_ms, cpu_ms, faults = [], [], []
    for _ in range(runs):
        f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        t0, c0 = time.perf_counter(), time.thread_time()
        plan = fan_out(leader, fld, cfg)
        times_ms.append(1e3 * (time.perf_counter() - t0))
        cpu_ms.append(1e3 * (time.thread_time() - c0))
        faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0)
    t0 = time.perf_counter()
    grid = make_grid(fld)
    counts = coverage_counts(grid, [SprayTrack(t.drone_id, t.position_m, t.spray, cfg.spray_radius_m)
                                    for t in plan.trajectories])
    stats = coverage_stats(grid, counts)
    coverage_ms = 1e3 * (time.perf_counter() - t0)
    return {
        "field": str(field_path),
        "fanout_median_ms": statistics.median(times_ms),
        "fanout_max_ms": max(times_ms),
        "fanout_cpu_median_ms": statistics.median(cpu_ms),
        "fanout_cpu_min_ms": min(cpu_ms),
        "minor_faults_median": statistics.median(faults),
        "heap_kept": heap_kept,
        "runs": runs,
        "leader_samples": leader.n,
        "n_samples": plan.trajectories[0].n,
        "duration_s": plan.trajectories[0].duration_s,
        "mission_duration_s": plan.trajectories[0].duration_s,
        "phase_duration_s": {ph.name.lower(): float(np.sum(plan.trajectories[0].phase == int(ph))) * cfg.dt_s
                             for ph in Phase},
        "min_clearance_m": plan.min_clearance_m,
        "keepout_margin_m": fld.keepout_margin_m,
        "min_separation_m": plan.min_separation_m,
        "path_length_m": list(plan.path_length_m),
        "planned_over_spray_pct": stats.over_spray_pct,
        "planned_under_spray_pct": stats.under_spray_pct,
        "planned_over_spray_m2": stats.over_spray_m2,
        "planned_under_spray_m2": stats.under_spray_m2,
        "outside_spray_m2": stats.outside_m2,
        "coverage_ms": coverage_ms,
        "deformed": list(plan.deformed),
        "max_speed_mps": [float(np.linalg.norm(t.velocity_mps, axis=1).max()) for t in plan.trajectories],
        "max_accel_mps2": [float(np.linalg.norm(t.acceleration_mps2, axis=1).max()) for t in plan.trajectories],
        # the separation when one drone runs late (a fleet hold's worst case): per phase, m
        **{f"desync_separation_{w:g}s_m": {ph.name.lower(): c.distance_m for ph, c in sorted(
            desync_separation(np.stack([t.position_m for t in plan.trajectories]), plan.trajectories[0].phase,
                              cfg.dt_s, w).items())} for w in (1.0, 2.0)},
        "targets": TARGETS,
    }


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry (``python -m agri_formation.bench --json OUT``)."""
    ap = argparse.ArgumentParser(prog="agri bench formation", description=__doc__.splitlines()[0])
    ap.add_argument("--json", required=True, type=Path, help="output JSON file")
    ap.add_argument("--runs", type=int, default=11, help="timed fan-outs (default 11)")
    ap.add_argument("--field", type=Path, default=None, help="field file (default: the paper's simulation field)")
    ap.add_argument("--desync-tolerance-s", type=float, default=1.0,
                    help="desync_plan: one drone this late on the transit and return (default 1, as fleet.py's "
                         "MAVLink backends)")
    ap.add_argument("--turn-speed-mps", type=float, default=2.0,
                    help="desync_plan: the leader's turn speed cap (default 2, as fleet.py's MAVLink backends)")
    ap.add_argument("--default-heap", action="store_true",
                    help="leave glibc's heap trimming as it is (formation_node keeps freed memory; see heap.py)")
    args = ap.parse_args(argv)
    if args.runs < 1:
        print("agri bench formation: --runs must be >= 1", file=sys.stderr)
        return 2
    heap_kept = not args.default_heap and keep_freed_heap()  # as formation_node does
    try:
        result = run(args.runs, args.field or _field_path(), heap_kept)
        result["desync_plan"] = desync_plan(load_field(args.field or _field_path()), args.desync_tolerance_s,
                                            args.turn_speed_mps)
        if args.field is None:
            result["field_test"] = run(max(args.runs // 3, 1), _field_path("paper_field_test.yaml"), heap_kept)
    except AgriError as exc:
        print(f"agri bench formation: {exc}", file=sys.stderr)
        return 2
    ft = result.get("field_test")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    print(
        f"formation: fan-out median {result['fanout_median_ms']:.1f} ms (CPU {result['fanout_cpu_median_ms']:.1f} ms) "
        f"over {args.runs} runs; "
        f"min clearance {result['min_clearance_m']:.3f} m, min separation {result['min_separation_m']:.3f} m; "
        f"planned over-spray {result['planned_over_spray_pct']:.3f} %, under-spray "
        f"{result['planned_under_spray_pct']:.3f} %; mission {result['mission_duration_s']:.1f} s"
        + f"; desync plan: mission {result['desync_plan']['mission_duration_s']:.1f} s, 1 s late >= "
        f"{min(result['desync_plan']['desync_separation_1s_m'].values()):.2f} m"
        + (f"; field test: mission {ft['mission_duration_s']:.1f} s, over/under "
           f"{ft['planned_over_spray_pct']:.3f}/{ft['planned_under_spray_pct']:.3f} %" if ft else "")
        + f"; wrote {args.json}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

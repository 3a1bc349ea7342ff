"""``./agri bench planner --json OUT``: leader planning time of each method.

Plans the paper's simulation field ``--runs`` times (50) with each method (``apf``,
``apf_classic``, ``astar``), the whole leader trajectory with its time law, and writes
``{"methods": {NAME: {"median_ms", "max_ms", "path_length_m", "max_curvature_1pm",
"keepout_entries", "reached", "first_plan_ms", ...}}, "astar_over_apf": ..., ...}``. Times
are wall clock (``Plan.planning_time_s``); ``cpu_median_ms`` is the thread CPU time of the
same calls (``plan_leader`` whole, its keep-out check of the samples included), which a
loaded machine disturbs less; ``minor_faults_median`` counts the fresh memory pages a
plan touches (after another method's plan the heap has usually been trimmed, so a new
trajectory's 1.5 MB arrive as page faults).

Start-up is reported apart, as a planner_node pays it: ``import_s`` is the time a fresh
Python process takes to import the planner, which loads the numba kernels from their
on-disk cache (or compiles them, some 10-20 s, when the cache is missing or stale);
``first_plan_ms`` is each method's first plan in the benchmark process (not in the
median: its first calls of each kernel and of shapely set up their dispatch).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from agri_common.errors import AgriError
from agri_common.field import load_field
from agri_planner.planner import Method, Plan, PlannerConfig, plan_leader

CONFIG_DIR = Path(__file__).resolve().parents[1] / "config"
PAPER_FIELDS = {"paper_sim_field": "paper_sim_field.yaml", "paper_field_test": "paper_field_test.yaml"}
"""The paper's fields benchmarked under ``"fields"`` (file names in the package's config/)."""


def _share_field(name: str = "paper_sim_field.yaml") -> Path:
    """A config field file: the source tree copy, else the installed one."""
    if (CONFIG_DIR / name).exists():
        return CONFIG_DIR / name
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("agri_planner")) / "config" / name


def bench_field(field_path: Path, runs: int) -> dict[str, Any]:
    """Every method on one field, and the A* / APF ratios (wall and CPU medians).

    The methods' runs are interleaved (run ``r`` of every method, then run ``r + 1``), so
    a change of the machine's load during the benchmark falls on all of them alike.
    """
    fld = load_field(field_path)
    entries: dict[str, dict[str, Any]] = {}
    timings: dict[Method, tuple[PlannerConfig, list[float], list[float], list[Plan], list[int]]] = {}
    for m in Method:
        cfg = PlannerConfig(method=m)
        try:
            first = plan_leader(fld, cfg)  # reported as first_plan_ms, not in the median
        except AgriError as exc:
            entries[m.value] = {"reached": False, "error": str(exc), "median_ms": None, "max_ms": None}
            continue
        entries[m.value] = {"first_plan_ms": first.planning_time_s * 1e3}
        timings[m] = (cfg, [], [], [first], [])
    for _ in range(runs):
        for cfg, times_ms, cpu_ms, last, faults in timings.values():
            f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
            c0 = time.thread_time()
            plan = plan_leader(fld, cfg)
            cpu_ms.append((time.thread_time() - c0) * 1e3)
            faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0)
            times_ms.append(plan.planning_time_s * 1e3)
            last[0] = plan
    for m, (_, times_ms, cpu_ms, last, faults) in timings.items():
        entries[m.value].update(_entry(times_ms, cpu_ms, last[0]))
        entries[m.value]["minor_faults_median"] = statistics.median(faults)
    methods = {m.value: entries[m.value] for m in Method}
    apf, astar = methods["apf"], methods["astar"]
    ok = apf["reached"] and astar["reached"]
    return {
        "field": str(field_path),
        "methods": methods,
        "astar_over_apf": astar["median_ms"] / apf["median_ms"] if ok else None,
        "astar_over_apf_cpu": astar["cpu_median_ms"] / apf["cpu_median_ms"] if ok else None,
    }


def _entry(times_ms: list[float], cpu_ms: list[float], plan: Plan) -> dict[str, Any]:
    """The figures of one benchmark entry from its runs and its last plan."""
    return {
        "median_ms": statistics.median(times_ms),
        "max_ms": max(times_ms),
        "min_ms": min(times_ms),
        "cpu_median_ms": statistics.median(cpu_ms),
        "runs": len(times_ms),
        "path_length_m": plan.path_length_m,
        "duration_s": plan.trajectory.duration_s,
        "max_curvature_1pm": plan.max_curvature_1pm,
        "keepout_entries": plan.keepout_entries,
        "min_clearance_m": plan.min_clearance_m,
        "reached": True,
    }


def import_seconds() -> float | None:
    """Seconds a fresh Python process takes to import the planner (kernels included)."""
    code = "import time; t = time.perf_counter(); import agri_planner.planner; print(time.perf_counter() - t)"
    try:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True)
        return float(out.stdout.strip().splitlines()[-1])
    except (OSError, subprocess.SubprocessError, ValueError, IndexError):
        return None


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    p = argparse.ArgumentParser(prog="agri bench planner", description=__doc__.splitlines()[0])
    p.add_argument("--json", type=Path, required=True, help="output JSON")
    p.add_argument("--runs", type=int, default=50)
    p.add_argument("--field", type=Path, default=None, help="field file (default: the paper's simulation field)")
    p.add_argument("--no-import-time", action="store_true", help="do not time a fresh process's import (import_s null)")
    args = p.parse_args(argv)
    if args.runs < 1:
        print("agri bench planner: --runs must be >= 1", file=sys.stderr)
        return 2
    load_before = os.getloadavg()[0]
    import_s = None if args.no_import_time else import_seconds()
    main_path = args.field or _share_field()
    fields = {name: bench_field(_share_field(file), args.runs) for name, file in PAPER_FIELDS.items()}
    main_entry = fields["paper_sim_field"] if args.field is None else bench_field(main_path, args.runs)
    methods = main_entry["methods"]
    out = {
        "benchmark": "planner",
        "field": str(main_path),
        "runs": args.runs,
        "machine": {"python": platform.python_version(), "processor": platform.machine(),
                    "cpus": os.cpu_count()},
        "load_average": {"before": load_before, "after": os.getloadavg()[0]},
        "import_s": import_s,
        "methods": methods,
        "astar_over_apf": main_entry["astar_over_apf"],
        "astar_over_apf_cpu": main_entry["astar_over_apf_cpu"],
        "fields": fields,
        "targets": {"apf_median_ms_max": 20.0, "astar_over_apf_min": 10.0, "keepout_entries": 0},
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
    for fname, entry in fields.items():
        print(f"{fname}:")
        for name, m in entry["methods"].items():
            if m["reached"]:
                print(f"  {name:12s} median {m['median_ms']:7.2f} ms (cpu {m['cpu_median_ms']:6.2f})  "
                      f"max {m['max_ms']:7.2f} ms  {m['path_length_m']:.1f} m  "
                      f"kappa_max {m['max_curvature_1pm']:.3f} 1/m  keep-out entries {m['keepout_entries']}  "
                      f"first {m['first_plan_ms']:.1f} ms")
            else:
                print(f"  {name:12s} failed: {m['error']}")
        r, rc = entry["astar_over_apf"], entry["astar_over_apf_cpu"]
        print(f"  astar / apf = {r:.1f} (cpu {rc:.1f})" if r and rc else "  astar / apf: n/a")
    imp = f"{import_s:.2f} s" if import_s is not None else "n/a"
    print(f"import (fresh process) {imp}; load average {out['load_average']['before']:.1f} -> "
          f"{out['load_average']['after']:.1f}  -> {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

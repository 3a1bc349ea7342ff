"""``./agri bench paper --json OUT``: reproduce the paper's Table 2 from recorded bags.

Flies the simulated 5-drone mission on the paper's field-test field (150 x 90 m,
poles at (22, 40), (68, 61), (95, 82), R0 1.5 m) twice, each time as a whole ROS
graph of separate processes recorded by ``recorder_node``:

- ``proposed``: improved APF planner + sliding-mode controller;
- ``baseline``: A* planner + cascaded PID controller.

The graph is the fleet's own (``agri_bringup.fleet.build_processes`` with
``config/fleet.yaml``: lockstep ``sim_node`` on ``/fleet/state``,
``controller_container``, ``formation_node``, ``planner_node``, ``mission_node``,
``recorder_node`` with ``use_sim_time``), with the variant's ``method`` of the
planner and the controllers, on a ROS domain of its own. The run ends when every
drone reports LANDED and the sim ran 2 s more (touchdown). Each bag is
then turned into a report (``agri_analysis.report``) and the JSON collects the
Table 2 columns of both reports, plus the paper's numbers for comparison.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from agri_analysis.mission_data import load_mission
from agri_analysis.report import MissionReport, build_report, write_report
from agri_common.errors import AgriError
from agri_common.launch import WORKSPACE_ROOT, NodeProcess, node_argv

N_DRONES = 5
FIELD_FILE = WORKSPACE_ROOT / "src" / "agri_planner" / "config" / "paper_field_test.yaml"
TABLE2_KEYS = (
    "max_tracking_error_m", "over_spray_m2", "over_spray_pct", "under_spray_m2", "under_spray_pct",
    "operation_time_s", "planning_time_s", "keepout_entries", "min_separation_m",
)
EXTRA_KEYS = ("rms_tracking_error_m", "min_obstacle_clearance_m", "spray_outside_m2", "planning_method")
PAPER_TABLE2 = {
    "proposed": {"planning_time_s": 1.2, "max_tracking_error_m": 0.21, "over_spray_m2": 41.6,
                 "over_spray_pct": 0.31, "under_spray_m2": 45.7, "under_spray_pct": 0.34, "operation_time_s": 239},
    "baseline": {"planning_time_s": 2.1, "max_tracking_error_m": 1.55, "over_spray_m2": 236.3,
                 "over_spray_pct": 1.75, "under_spray_m2": 252.4, "under_spray_pct": 1.87, "operation_time_s": 251},
}
"""The paper's Table 2 (field test)."""


@dataclass(frozen=True)
class Variant:
    """One configuration of the bench."""

    name: str
    planner_method: str
    controller_method: str


VARIANTS = (Variant("proposed", "apf", "smc"), Variant("baseline", "astar", "pid"))


def _processes(v: Variant, bag: Path, logs: Path, env: dict[str, str]) -> list[NodeProcess]:
    """The fleet's own process list (agri_bringup.fleet, config/fleet.yaml) on the
    field-test field, recorded to ``bag``, with this variant's planner and controller."""
    from agri_bringup.fleet import FleetOptions, build_processes

    method = {"planner": v.planner_method, "controller_container": v.controller_method}
    procs = []
    for spec in build_processes(FleetOptions(field_file=FIELD_FILE, bag_path=str(bag))):
        args = list(spec.ros_args)
        if spec.name in method:
            args += ["-p", f"method:={method[spec.name]}"]
        if spec.name == "sim":  # a slow controller on a loaded machine delays, never drops, a drone
            args += ["-p", "lockstep_drone_timeout_s:=0.0"]
        procs.append(NodeProcess(node_argv(spec.pkg, spec.exe, ros_args=args), logs / f"{spec.name}.log", env))
    return procs


def fly(v: Variant, out: Path, timeout_s: float) -> tuple[Path, float, bool]:
    """Run one variant's graph; returns (bag, wall time, completed)."""
    from agri_analysis.bench_watch_node import wait_for_mission_end

    bag = out / "bags" / v.name
    if bag.exists():
        raise AgriError(f"{bag}: exists already; choose another --out")
    procs = _processes(v, bag, out / "logs" / v.name, dict(os.environ))
    t0 = time.monotonic()
    for p in procs:
        p.start()
    rec, others = procs[0], procs[1:]
    nodes = [p for p in others if "mission_node" not in p.argv[0]]  # the mission node exits on completion
    try:
        done = wait_for_mission_end(
            N_DRONES, timeout_s, lambda: all(p.poll() is None for p in [rec, *nodes]), lambda s: print(s, flush=True)
        )
    finally:
        rec.send(signal.SIGINT)
        try:
            rec.wait(20.0)
        finally:
            for p in [*others, rec]:
                p.stop()
    for p in procs:
        if p.poll() not in (0, -signal.SIGINT, None):
            print(f"  note: {p.argv[0]} exited with {p.poll()}; see {p.log_path}", flush=True)
    return bag, time.monotonic() - t0, done


def _row(r: MissionReport) -> dict[str, object]:
    d = json.loads(r.to_json())
    return {k: d[k] for k in (*TABLE2_KEYS, *EXTRA_KEYS)}


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    p = argparse.ArgumentParser(prog="agri bench paper", description=__doc__.splitlines()[0])
    p.add_argument("--json", type=Path, required=True, help="output JSON file")
    p.add_argument("--out", type=Path, default=None, help="bags, logs and reports (default: next to --json)")
    p.add_argument("--timeout", type=float, default=1500.0, help="wall timeout per run (s)")
    p.add_argument("--only", choices=[v.name for v in VARIANTS], default=None, help="fly one variant")
    args = p.parse_args(argv)
    out = args.out or args.json.parent / f"paper_bench_{time.strftime('%Y%m%dT%H%M%S')}"
    # a ROS domain of our own: other graphs on this machine must not mix into the bags
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(150, 230)))
    results: dict[str, object] = {}
    try:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        for v in VARIANTS:
            if args.only and v.name != args.only:
                continue
            print(f"{v.name}: {v.planner_method} + {v.controller_method} (domain {os.environ['ROS_DOMAIN_ID']})",
                  flush=True)
            bag, wall_s, done = fly(v, out, args.timeout)
            data = build_report(load_mission(bag))
            write_report(data, out / "reports" / v.name)
            row = _row(data.report)
            row.update({"bag": str(bag), "wall_time_s": round(wall_s, 1), "completed": done})
            results[v.name] = row
            print(f"  {v.name}: " + ", ".join(f"{k}={row[k]}" for k in TABLE2_KEYS), flush=True)
    except (AgriError, OSError) as exc:
        print(f"agri bench paper: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("agri bench paper: interrupted", file=sys.stderr)
        return 130
    results["paper_table2"] = PAPER_TABLE2
    args.json.write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

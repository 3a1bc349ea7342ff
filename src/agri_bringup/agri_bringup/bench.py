"""``./agri bench fleet --json OUT``: real-time factor of the ROS-graph mission in
lockstep (5 and 20 drones), CPU seconds per node, and the control-step round trip.

Each size runs ``scripts/fleet.sh`` (the same processes as ``./agri fleet``, no
recorder unless ``--record``) with ``measure_roundtrip``: mission_node times
/fleet/state step k -> /fleet/command step k on raw subscriptions.

Start-up and flying are reported separately. ``startup_wall_s`` runs from the
start of fleet.sh to the first progress tick of mission_node that sees the sim
advancing (planning, reference fan-out and conversion, discovery, step 0);
``rtf`` is sim time / wall time from that tick to the end (the flying part) and
``rtf_with_startup`` is the sim time flown / the whole wall time. Every node's
CPU is sampled from /proc every ``CPU_SAMPLE_PERIOD_S`` and split at the same
instants: ``cpu_startup_s`` and ``cpu_flying_s`` per node, and
``cpu_us_per_step`` = flying CPU / control steps flown.

The 5-drone run flies the whole mission (or ``--sim-time-5`` s of it); the
20-drone run stops at ``--sim-time-20`` s of sim time, on a generated
150 x 240 m field (``bench_wide_field.yaml`` in the output dir; the paper's is
90 m wide and 20 lanes of 6 m do not fit) with 70 m turn margins.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import yaml

from agri_bringup.fleet import DEFAULT_PARAMS_FILE
from agri_bringup.proc_cpu import CpuTimeline, read_pid_files
from agri_common.launch import WORKSPACE_ROOT

FLEET_SH = WORKSPACE_ROOT / "src" / "agri_bringup" / "scripts" / "fleet.sh"
CPU_SAMPLE_PERIOD_S = 0.25
CONTROL_RATE_HZ = 100.0
WIDE_TURN_MARGIN_M = 70.0
WIDE_FIELD = """\
# bench field for 20 drones: 20 lanes x 6 m = a 120 m swath; spraying drones must stay
# within the field (+ margin), so the field is two swaths (240 m) wide: two passes
name: bench-wide
keepout_margin_m: 1.0
boundary: [[0, 0], [150, 0], [150, 240], [0, 240]]
obstacles:
  - {name: tree, center: [40, 30], radius_m: 3.0}
  - {name: water_tower, center: [90, 150], radius_m: 7.5}
"""

def _wide_params(out: Path) -> Path:
    """fleet.yaml with turn margins for a 120 m swath (a turn needs runout + swath / 2 = 63 m)."""
    doc = yaml.safe_load(DEFAULT_PARAMS_FILE.read_text(encoding="utf-8"))
    for node in ("planner", "formation"):
        doc[node]["ros__parameters"]["turn_margin_m"] = WIDE_TURN_MARGIN_M
    path = out / "bench_wide_params.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return path


def run_size(out: Path, n: int, max_sim_s: float, timeout_s: float, *, record: bool = False) -> dict[str, object]:
    """One fleet.sh run of ``n`` drones: its summary, the start-up / flying split, CPU per node."""
    logs = out / f"logs_{n}"
    summary_path = out / f"summary_{n}.json"
    argv = [str(FLEET_SH), "--log-dir", str(logs), "--drones", str(n), "--summary", str(summary_path),
            "--measure-roundtrip", "--max-sim-time", str(max_sim_s)]
    if record:
        argv += ["--bag", str(out / f"bag_{n}")]
    if n > 15:  # the paper's field is 90 m wide: 15 lanes of 6 m at most
        wide = out / "bench_wide_field.yaml"
        wide.write_text(WIDE_FIELD, encoding="utf-8")
        argv += ["--field", str(wide), "--params", str(_wide_params(out))]
    for stale in (summary_path, *logs.glob("*.pid")):
        stale.unlink(missing_ok=True)
    timeline = CpuTimeline()
    t0 = time.monotonic()
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rc: int | None = None
    try:
        while rc is None:
            timeline.sample_pids(read_pid_files(logs) if logs.is_dir() else {})
            if time.monotonic() - t0 > timeout_s:
                raise subprocess.TimeoutExpired(argv, timeout_s)
            try:
                rc = proc.wait(timeout=CPU_SAMPLE_PERIOD_S)
            except subprocess.TimeoutExpired:
                continue
    except (subprocess.TimeoutExpired, KeyboardInterrupt):
        proc.send_signal(signal.SIGINT)  # fleet.sh stops every node it started
        proc.wait()
        rc = -1
    t_done = time.monotonic()
    summary: dict[str, object] = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    cpu: dict[str, float] = {}
    if (logs / "cpu.tsv").exists():
        with (logs / "cpu.tsv").open() as fh:
            cpu = {row[0]: float(row[1]) for row in csv.reader(fh, delimiter="\t") if len(row) == 2}
    result: dict[str, object] = {"returncode": rc, "wall_total_s": t_done - t0, "summary": summary, "cpu_s": cpu}
    result.update(_split(summary, timeline, t0))
    return result


def _split(summary: dict[str, object], timeline: CpuTimeline, t0: float) -> dict[str, object]:
    """Start-up and flying parts of one run (empty when the sim never advanced)."""
    start, end = summary.get("flight_start_monotonic_s"), summary.get("end_monotonic_s")
    sim0, sim1 = summary.get("flight_start_sim_s"), summary.get("sim_time_s")
    if not all(isinstance(v, int | float) for v in (start, end, sim0, sim1)):
        return {}
    start_s, end_s, sim0_s, sim1_s = float(start), float(end), float(sim0), float(sim1)  # type: ignore[arg-type]
    before, during = timeline.split(start_s, end_s)
    steps = max(round((sim1_s - sim0_s) * CONTROL_RATE_HZ), 1)
    return {
        "startup_wall_s": round(start_s - t0, 3),
        "flying_wall_s": round(end_s - start_s, 3),
        "flying_sim_s": round(sim1_s - sim0_s, 3),
        "rtf_with_startup": sim1_s / (end_s - t0) if end_s > t0 else None,
        "cpu_startup_s": before,
        "cpu_flying_s": during,
        "cpu_us_per_step": {name: round(v / steps * 1e6, 1) for name, v in during.items()},
    }


def _summary(run: dict[str, object]) -> dict[str, object]:
    value = run["summary"]
    return value if isinstance(value, dict) else {}


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    p = argparse.ArgumentParser(prog="agri bench fleet", description=__doc__.splitlines()[0])
    p.add_argument("--json", type=Path, required=True, help="write the results here")
    p.add_argument("--sim-time-5", type=float, default=0.0, help="sim seconds flown by the 5-drone run (0: all)")
    p.add_argument("--sim-time-20", type=float, default=60.0, help="sim seconds flown by the 20-drone run")
    p.add_argument("--timeout", type=float, default=900.0, help="wall limit per run (s)")
    p.add_argument("--record", action="store_true", help="run the recorder too (bags in the output dir)")
    args = p.parse_args(argv)
    out = args.json.resolve().parent / (args.json.stem + "_runs")
    out.mkdir(parents=True, exist_ok=True)
    load_start = os.getloadavg()[0]
    runs = {5: run_size(out, 5, args.sim_time_5, args.timeout, record=args.record),
            20: run_size(out, 20, args.sim_time_20, args.timeout, record=args.record)}
    s5, s20 = _summary(runs[5]), _summary(runs[20])
    result: dict[str, object] = {
        "rtf_5": s5.get("rtf"), "rtf_20": s20.get("rtf"),
        "rtf_with_startup_5": runs[5].get("rtf_with_startup"), "rtf_with_startup_20": runs[20].get("rtf_with_startup"),
        "startup_wall_s_5": runs[5].get("startup_wall_s"), "startup_wall_s_20": runs[20].get("startup_wall_s"),
        "flying_wall_s_5": runs[5].get("flying_wall_s"), "flying_wall_s_20": runs[20].get("flying_wall_s"),
        "cpu_s": runs[5]["cpu_s"], "cpu_s_20": runs[20]["cpu_s"],
        "cpu_startup_s_5": runs[5].get("cpu_startup_s"), "cpu_flying_s_5": runs[5].get("cpu_flying_s"),
        "cpu_us_per_step_5": runs[5].get("cpu_us_per_step"),
        "cpu_startup_s_20": runs[20].get("cpu_startup_s"), "cpu_flying_s_20": runs[20].get("cpu_flying_s"),
        "cpu_us_per_step_20": runs[20].get("cpu_us_per_step"),
        "recorder": args.record,
        "roundtrip_median_ms": s5.get("roundtrip_median_ms"), "roundtrip_p99_ms": s5.get("roundtrip_p99_ms"),
        "roundtrip_median_ms_20": s20.get("roundtrip_median_ms"), "roundtrip_p99_ms_20": s20.get("roundtrip_p99_ms"),
        "sim_time_s_5": s5.get("sim_time_s"), "sim_time_s_20": s20.get("sim_time_s"),
        "outcome_5": s5.get("outcome"), "outcome_20": s20.get("outcome"),
        "wall_total_s_5": runs[5]["wall_total_s"], "wall_total_s_20": runs[20]["wall_total_s"],
        "load_avg_1min_at_start": load_start, "load_avg_1min_at_end": os.getloadavg()[0], "cores": os.cpu_count(),
        "targets": {"rtf_5": 10.0, "rtf_20": 1.0},
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    print(f"fleet bench: rtf_5 {result['rtf_5']}, rtf_20 {result['rtf_20']} (flying); start-up "
          f"{result['startup_wall_s_5']} s / {result['startup_wall_s_20']} s; round trip median "
          f"{result['roundtrip_median_ms']} ms p99 {result['roundtrip_p99_ms']} ms (5 drones); "
          f"load {load_start:.1f} -> {os.getloadavg()[0]:.1f} on {result['cores']} cores -> {args.json}")
    ok = all(r["returncode"] == 0 for r in runs.values())
    if not ok:
        print(f"fleet bench: a run failed; logs in {out}", file=sys.stderr)
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())

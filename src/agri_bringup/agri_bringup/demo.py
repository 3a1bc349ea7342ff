"""``./agri demo``: fly the paper's 5-drone mission on the simulation field, in
lockstep, recorded to MCAP, then report it.

Runs ``scripts/fleet.sh`` (the same processes as ``./agri fleet``) with a bag and
a log directory under ``--out`` (default ``log/demo/<UTC time>``), shows
mission_node's progress on one line while flying, then builds the report
(``agri_analysis.report``) and prints a Table-2-style summary and the paths of
``report.md`` and the PNGs.
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import time
from pathlib import Path

from agri_analysis.mission_data import load_mission
from agri_analysis.report import MissionReport, build_report, write_report
from agri_common.errors import AgriError
from agri_common.launch import WORKSPACE_ROOT

FLEET_SH = WORKSPACE_ROOT / "src" / "agri_bringup" / "scripts" / "fleet.sh"
SPRAY_RADIUS_M = 3.0
RESOLUTION_M = 0.25


def fly(out: Path, seed: int, extra: list[str], show: bool = True) -> int:
    """Run fleet.sh until the mission ends; returns its exit status."""
    argv = [str(FLEET_SH), "--log-dir", str(out / "logs"), "--bag", str(out / "bag"),
            "--summary", str(out / "summary.json"), "--seed", str(seed), *extra]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1)
    try:
        _follow(proc, show)
    except KeyboardInterrupt:
        sys.stdout.write("\nagri demo: interrupted; stopping the fleet ...\n")
        proc.send_signal(signal.SIGINT)  # fleet.sh stops every node, the recorder last
        proc.wait()
        raise
    rc = proc.wait()
    if show:
        sys.stdout.write("\n")
    return rc


def _follow(proc: subprocess.Popen[str], show: bool) -> None:
    """Show fleet.sh's output: mission_node's progress on one line, events on their own."""
    if proc.stdout is None:
        return
    t0 = time.monotonic()
    for line in proc.stdout:
        text = line.rstrip()
        if "progress" in text and "] [mission]:" in text:
            if show:
                msg = text.split("]: ", 1)[-1]
                sys.stdout.write(f"\r  {time.monotonic() - t0:5.0f} s wall | {msg}\033[K")
                sys.stdout.flush()
        elif show and ("fleet:" in text or "ERROR" in text or "mission " in text):
            sys.stdout.write(("\n" if "mission " in text else "") + f"  {text}\n")


def table2(r: MissionReport) -> str:
    """The report as a Table-2-style text table."""
    rows = [
        ("planning method", r.planning_method),
        ("planning time (s)", f"{r.planning_time_s:.2f}"),
        ("max tracking error (m)", f"{r.max_tracking_error_m:.3f}"),
        ("rms tracking error (m)", f"{r.rms_tracking_error_m:.3f}"),
        ("over-spray (m², %)", f"{r.over_spray_m2:.1f}  ({r.over_spray_pct:.2f} %)"),
        ("under-spray (m², %)", f"{r.under_spray_m2:.1f}  ({r.under_spray_pct:.2f} %)"),
        ("operation time (s)", f"{r.operation_time_s:.1f}"),
        ("keep-out entries", str(r.keepout_entries)),
        ("min separation (m)", f"{r.min_separation_m:.2f}"),
        ("min obstacle clearance (m)", f"{r.min_obstacle_clearance_m:.2f}"),
    ]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    p = argparse.ArgumentParser(prog="agri demo", description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=None, help="output directory (default log/demo/<UTC time>)")
    p.add_argument("--seed", type=int, default=0, help="disturbance seed")
    args, extra = p.parse_known_args(argv)
    out = args.out or WORKSPACE_ROOT / "log" / "demo" / time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    if (out / "bag").exists():
        print(f"agri demo: {out / 'bag'} exists already; choose another --out", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    print(f"agri demo: 5 drones, paper simulation field, lockstep, recording to {out / 'bag'}")
    t0 = time.monotonic()
    try:
        rc = fly(out, args.seed, extra)
    except KeyboardInterrupt:
        return 130
    t_fly = time.monotonic() - t0
    if rc != 0:
        print(f"agri demo: the fleet ended with status {rc}; logs in {out / 'logs'}", file=sys.stderr)
        return 1
    print(f"agri demo: flown in {t_fly:.0f} s wall; building the report ...")
    try:
        data = build_report(load_mission(out / "bag", progress=False), SPRAY_RADIUS_M, RESOLUTION_M)
        paths = write_report(data, out / "report")
    except (AgriError, OSError) as exc:
        print(f"agri demo: report failed: {exc}", file=sys.stderr)
        return 1
    print("\nTable 2 (simulation, 5 drones, SMC + improved APF):")
    print(table2(data.report))
    for path in paths:
        print(f"  {path}")
    print(f"agri demo: done in {time.monotonic() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

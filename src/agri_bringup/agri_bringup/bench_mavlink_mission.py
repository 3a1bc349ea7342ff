"""``./agri bench mavlink-mission --json OUT``: the paper's whole mission through MAVLink.

Flies the paper simulation field's 5 references (planner + formation) twice with
the same wind, gusts and seed (``agri_bringup.mavlink_mission``): directly by the
SMC controller on the sim core, and by 5 bridge cores against 5 simulated
ArduCopters over loopback MAVLink 2 on one fake clock (the numbers do not depend
on the machine's load; the wall time does). Writes, per drone and for the fleet,
the max and RMS tracking error of both flights, the mission time of each drone's
worst error, and ``max_error_ratio`` = fleet max via MAVLink / fleet max direct
(issue #8: within 2). ``--t-end S`` stops at S s of mission time (default: the
whole mission, take-off to touchdown).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from agri_bringup.mavlink_mission import (
    DEFAULT_SEED,
    Flight,
    MissionFlightError,
    fly_direct,
    fly_via_mavlink,
    paper_mission_references,
)

TARGET_RATIO = 2.0


def _summary(f: Flight) -> dict[str, Any]:
    return {"max_m": [round(v, 4) for v in f.max_m()], "rms_m": [round(v, 4) for v in f.rms_m()],
            "worst_at_s": [round(v, 2) for v in f.worst_time_s()], "fleet_max_m": round(max(f.max_m()), 4),
            "samples": [len(e) for e in f.errors_m]}


def run(t_end_s: float | None, seed: int) -> dict[str, Any]:
    """Both flights; the result dictionary."""
    refs = paper_mission_references()
    t_end = float(refs[0].t_s[-1]) if t_end_s is None else t_end_s
    t0 = time.monotonic()
    direct = fly_direct(refs, t_end, seed)
    t1 = time.monotonic()
    mavlink = fly_via_mavlink(refs, t_end, seed)
    t2 = time.monotonic()
    ratio = max(mavlink.max_m()) / max(direct.max_m())
    return {
        "field": "paper simulation field", "n_drones": len(refs), "seed": seed, "mission_time_s": round(t_end, 2),
        "vehicle_frames": "each vehicle's EKF origin at its home, placed by its bridge from GPS_GLOBAL_ORIGIN",
        "direct": _summary(direct), "mavlink": _summary(mavlink), "max_error_ratio": round(ratio, 3),
        "target_ratio": TARGET_RATIO, "ratio_met": ratio <= TARGET_RATIO,
        "wall_s": {"direct": round(t1 - t0, 1), "mavlink": round(t2 - t1, 1)},
    }


def main(argv: list[str] | None = None) -> int:
    """Entry point; exits 2 on bad arguments or a flight that could not be flown."""
    ap = argparse.ArgumentParser(prog="agri bench mavlink-mission", description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", type=Path, required=True, help="where to write the results")
    ap.add_argument("--t-end", type=float, default=None, help="stop at this mission time (s; default: all of it)")
    ap.add_argument("--seed", type=int, default=DEFAULT_SEED, help="disturbance seed of both flights")
    args = ap.parse_args(argv)
    if args.t_end is not None and not args.t_end > 0.0:
        print(f"agri bench mavlink-mission: --t-end must be > 0, got {args.t_end}", file=sys.stderr)
        return 2
    try:
        result = run(args.t_end, args.seed)
    except MissionFlightError as exc:
        print(f"agri bench mavlink-mission: the MAVLink flight failed: {exc}", file=sys.stderr)
        return 2
    tmp = args.json.with_name(args.json.name + ".tmp")
    try:
        tmp.write_text(json.dumps(result, indent=2) + "\n")
        tmp.replace(args.json)
    except OSError as exc:
        print(f"agri bench mavlink-mission: cannot write {args.json}: {exc}", file=sys.stderr)
        return 2
    d, m = result["direct"], result["mavlink"]
    print(f"mavlink-mission: max tracking error direct {d['fleet_max_m']:.3f} m, via MAVLink "
          f"{m['fleet_max_m']:.3f} m (ratio {result['max_error_ratio']:.2f}, target <= {TARGET_RATIO:g}); "
          f"RMS via MAVLink {max(m['rms_m']):.3f} m")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

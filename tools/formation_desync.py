#!/usr/bin/env python3
"""How close two drones of a formation plan come when one runs late: the fleet hold's worst case.

The formation guarantees the minimum separation at *equal* reference time. A drone that stops
(a radio drop) while the others slow down along their paths is out of step by a second or two.
Prints, per phase, the closest approach :func:`agri_formation.desync.desync_separation`
finds when one drone runs up to ``--max-shift-s`` late.

    tools/formation_desync.py [FIELD.yaml] [--max-shift-s 2] [--drones 5] [--desync-tolerance-s 1]

Run inside the workspace environment (``eval "$(./agri env)"``). Exit 2 on a bad field file.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def main(argv: list[str] | None = None) -> int:
    from agri_common.errors import AgriError
    from agri_common.field import load_field
    from agri_formation.config import FormationConfig, MissionConfig
    from agri_formation.desync import desync_separation
    from agri_formation.fanout import fan_out
    from agri_planner.planner import plan_leader

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = Path(__file__).resolve().parents[1] / "src/agri_planner/config/paper_sim_field.yaml"
    ap.add_argument("field", nargs="?", type=Path, default=default)
    ap.add_argument("--max-shift-s", type=float, default=2.0)
    ap.add_argument("--drones", type=int, default=5)
    ap.add_argument("--desync-tolerance-s", type=float, default=0.0,
                    help="plan the transit and return for one drone this late (MissionConfig.desync_tolerance_s)")
    ns = ap.parse_args(argv)
    try:
        fld = load_field(ns.field)
        plan = fan_out(plan_leader(fld).trajectory, fld, FormationConfig(n_drones=ns.drones),
                       MissionConfig(desync_tolerance_s=ns.desync_tolerance_s))
    except AgriError as exc:
        print(f"formation_desync: {exc}", file=sys.stderr)
        return 2
    tr = plan.trajectories
    worst = desync_separation(np.stack([t.position_m for t in tr]), tr[0].phase,
                              float(tr[0].t_s[1] - tr[0].t_s[0]), ns.max_shift_s)
    print(f"{fld.name}: {len(tr)} drones, one drone late by up to {ns.max_shift_s:g} s, "
          f"mission {tr[0].t_s[-1]:.2f} s (desync tolerance {ns.desync_tolerance_s:g} s)")
    for ph, c in sorted(worst.items()):
        print(f"  {ph.name:8s} {c.distance_m:6.2f} m  (drone {c.late_drone} {c.late_by_s:.2f} s late, "
              f"near drone {c.other_drone})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

#!/usr/bin/env python3
"""How close two drones of a formation plan come when one runs late: the fleet hold's worst case.

The formation guarantees the minimum separation at *equal* reference time. A drone that stops
(a radio drop) while the others slow down along their paths is out of step by a second or two.
For every ordered pair (i, j) and every shift s in [0, W] (step 0.05 s), this takes
min_k |p_i(k) - p_j(k + s)| over the airborne samples, and prints, per phase, the smallest
distance and where it occurs.

    tools/formation_desync.py [FIELD.yaml] [--max-shift-s 2] [--drones 5]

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
    from agri_common.types import Phase
    from agri_formation.config import FormationConfig
    from agri_formation.fanout import fan_out
    from agri_planner.planner import plan_leader

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = Path(__file__).resolve().parents[1] / "src/agri_planner/config/paper_sim_field.yaml"
    ap.add_argument("field", nargs="?", type=Path, default=default)
    ap.add_argument("--max-shift-s", type=float, default=2.0)
    ap.add_argument("--drones", type=int, default=5)
    ns = ap.parse_args(argv)
    try:
        fld = load_field(ns.field)
        plan = fan_out(plan_leader(fld).trajectory, fld, FormationConfig(n_drones=ns.drones))
    except AgriError as exc:
        print(f"formation_desync: {exc}", file=sys.stderr)
        return 2
    tr = plan.trajectories
    dt = float(tr[0].t_s[1] - tr[0].t_s[0])
    phase = tr[0].phase
    pos = np.stack([t.position_m[:, :2] for t in tr])
    air = (phase != int(Phase.TAKEOFF)) & (phase != int(Phase.LANDING))
    n_s = pos.shape[1]
    worst: dict[str, tuple[float, int, int, float]] = {}
    for shift in range(0, int(ns.max_shift_s / dt) + 1, max(round(0.05 / dt), 1)):
        ok = air[: n_s - shift] & air[shift:]
        for i in range(len(tr)):
            for j in range(len(tr)):
                if i == j:
                    continue
                d = np.linalg.norm(pos[i, : n_s - shift] - pos[j, shift:], axis=1)
                d[~ok] = np.inf
                k = int(np.argmin(d))
                name = Phase(int(phase[k])).name
                if d[k] < worst.get(name, (np.inf, 0, 0, 0.0))[0]:
                    worst[name] = (float(d[k]), j, i, shift * dt)
    print(f"{fld.name}: {len(tr)} drones, one drone late by up to {ns.max_shift_s:g} s")
    for name, (d, late, other, s) in sorted(worst.items()):
        print(f"  {name:8s} {d:6.2f} m  (drone {late} {s:.2f} s late, near drone {other})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

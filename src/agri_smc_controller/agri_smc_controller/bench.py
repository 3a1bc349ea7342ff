"""``./agri bench tracking --json OUT``: closed-loop tracking of the SMC (sat, sgn) and the PID.

Controller core + sim core (no ROS) on the paper's simulation field, every drone,
default disturbances (3 m/s wind, gusts to 5 m/s, drag, random d_v/d_omega; the
tank drains while spraying). The per-drone references are the project's own
pipeline: agri_planner's ``plan_leader`` then agri_formation's ``fan_out`` (whole
mission: take-off, transit, passes, turns, return, landing); only when those
packages cannot be imported does it fall back to agri_sim's stand-in mission,
and the JSON says which (``reference_source``).

Writes ``{"smc_sat": {...}, "smc_sgn": {...}, "pid": {...}, ...}``; each entry:
max_error_m and rms_error_m (all drones, take-off and landing excluded),
max_error_detour_m (reference within 10 m of an obstacle's surface), chattering
(total variation of thrust (N) plus moments (N m) per second, mean over drones),
its two parts, the per-drone maxima, the wall time, and the cost of one controller
``update`` and of one runtime step with reference sampling (update_us, runtime_step_us).
Targets: smc_sat.max_error_m <= 0.05; smc_sat.chattering well below smc_sgn's.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agri_common.field import Field, load_field
from agri_common.trajectory import Trajectory
from agri_common.types import Controller
from agri_common.vehicle import VehicleParams
from agri_sim.disturbance import DisturbanceConfig
from agri_smc_controller.closed_loop import fleet_at_references, run_closed_loop
from agri_smc_controller.config import PidConfig, SmcConfig, Switching
from agri_smc_controller.metrics import tracking_metrics
from agri_smc_controller.pid import PidController
from agri_smc_controller.runtime import ControllerRuntime
from agri_smc_controller.smc import SmcController

TARGET_MAX_ERROR_M = 0.05
CONTROL_RATE_HZ = 100.0
SETTLE_S = 3.0
"""Time on the ground after the end of the references, to let every drone land (s)."""


def paper_field() -> Field:
    """The paper's simulation field (agri_planner's config, else the same numbers inline)."""
    try:
        from ament_index_python.packages import get_package_share_directory

        return load_field(Path(get_package_share_directory("agri_planner")) / "config" / "paper_sim_field.yaml")
    except (ImportError, LookupError, OSError):
        from agri_common.field import field_from_dict

        return field_from_dict({
            "name": "paper-simulation", "keepout_margin_m": 1.0,
            "boundary": [[0, 0], [150, 0], [150, 90], [0, 90]],
            "obstacles": [{"name": "tree", "center": [20, 3], "radius_m": 3.0},
                          {"name": "water_tower", "center": [60, 57], "radius_m": 7.5},
                          {"name": "pylon", "center": [120, 85], "radius_m": 5.0}],
        })


def mission_references(field: Field) -> tuple[list[Trajectory], str]:
    """Every drone's whole-mission reference and where it came from."""
    try:
        from agri_formation.fanout import fan_out
        from agri_planner.planner import plan_leader
    except ImportError:
        from agri_sim.mission import mission_trajectories

        return list(mission_trajectories(5)), "agri_sim.mission stand-in"
    plan = plan_leader(field)
    return list(fan_out(plan.trajectory, field).trajectories), "agri_planner.plan_leader + agri_formation.fan_out"


def run_method(make: Callable[[], Controller], refs: Sequence[Trajectory], field: Field, seed: int,
               vehicle: VehicleParams) -> dict[str, Any]:
    """Fly every reference with fresh controllers from ``make``; metrics as a dict."""
    sim, runtimes = fleet_at_references(refs, make, vehicle, DisturbanceConfig(seed=seed))
    steps = int((max(r.duration_s for r in refs) + SETTLE_S) * CONTROL_RATE_HZ)
    t0 = time.perf_counter()
    log = run_closed_loop(sim, runtimes, steps)
    wall = time.perf_counter() - t0
    out: dict[str, Any] = tracking_metrics(log, field, 1.0 / CONTROL_RATE_HZ).as_dict()
    tank0 = vehicle.initial_tank_l
    out["payload_sprayed_fraction"] = round(float(np.mean((tank0 - sim.tank_l()) / tank0)), 3) if tank0 else 0.0
    out["landed_at_end"] = bool(np.all(sim.landed))
    out["wall_s"] = round(wall, 2)
    return out


def update_cost_us(make: Callable[[], Controller], ref: Trajectory, n: int = 20000) -> dict[str, float]:
    """Median wall cost of one ``update`` and of one runtime step (reference sampling included) (us)."""
    from agri_common.types import DroneStateCore

    k = ref.n // 2
    state = DroneStateCore(ref.position_m[k] + 0.01, ref.velocity_mps[k].copy(), np.zeros(3), np.zeros(3), 35.0,
                           tank_l=11.0)
    point = ref.sample(float(ref.t_s[k]))
    ctrl = make()
    rt = ControllerRuntime(0, make())
    rt.set_reference(ref, stamp_s=1e-9)
    t_k = float(ref.t_s[k])

    def update(i: int) -> object:
        return ctrl.update(0.01 * i, state, point)

    def runtime_step(i: int) -> object:  # the reference time cycles over one second of the mission
        return rt.on_state(i, t_k + 0.01 * (i % 100), state)

    calls: tuple[tuple[str, Callable[[int], object]], ...] = (("update_us", update), ("runtime_step_us", runtime_step))
    out: dict[str, float] = {}
    for name, call in calls:
        samples = []
        for rep in range(5):
            t0 = time.perf_counter()
            for i in range(n // 5):
                call(rep * n + i + 1)
            samples.append((time.perf_counter() - t0) / (n // 5) * 1e6)
        out[name] = round(float(np.median(samples)), 2)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark and write the JSON."""
    ap = argparse.ArgumentParser(prog="agri bench tracking", description=__doc__.splitlines()[0])
    ap.add_argument("--json", required=True, type=Path, help="output JSON file")
    ap.add_argument("--seed", type=int, default=0, help="disturbance seed")
    args = ap.parse_args(argv)
    vehicle = VehicleParams()
    field = paper_field()
    refs, source = mission_references(field)
    methods: dict[str, Callable[[], Controller]] = {
        "smc_sat": lambda: SmcController(SmcConfig(switching=Switching.SAT, vehicle=vehicle)),
        "smc_sgn": lambda: SmcController(SmcConfig(switching=Switching.SGN, vehicle=vehicle)),
        "pid": lambda: PidController(PidConfig(vehicle=vehicle)),
    }
    result: dict[str, Any] = {}
    for name, make in methods.items():
        result[name] = run_method(make, refs, field, args.seed, vehicle)
        result[name].update(update_cost_us(make, refs[0]))
        r = result[name]
        print(f"{name:8s} max {r['max_error_m']:.4f} m  rms {r['rms_error_m']:.4f} m  "
              f"detour {r['max_error_detour_m']:.4f} m  chattering {r['chattering']:.0f}/s  "
              f"update {r['update_us']} us  ({r['wall_s']} s)")
    sat, sgn = result["smc_sat"], result["smc_sgn"]
    result["reference_source"] = source
    result["mission_s"] = round(max(r.duration_s for r in refs), 2)
    result["n_drones"] = len(refs)
    # Feasibility of the references themselves: the 35 deg tilt gives about 6.9 m/s^2 horizontally.
    result["reference_max_accel_mps2"] = [round(float(np.linalg.norm(r.acceleration_mps2, axis=1).max()), 2)
                                          for r in refs]
    result["seed"] = args.seed
    result["targets"] = {
        "smc_sat_max_error_m": TARGET_MAX_ERROR_M,
        "met_max_error": sat["max_error_m"] <= TARGET_MAX_ERROR_M,
        "chattering_ratio_sgn_over_sat": round(sgn["chattering"] / sat["chattering"], 2) if sat["chattering"] else None,
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    print(f"references: {source}; wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""``./agri bench sim --json OUT``: speed of the simulator core alone (no ROS).

Writes a JSON object with:
- ``steps_per_s``: control steps (each ``substeps`` RK4 substeps at 1 kHz) per
  wall second for 5 drones, command held (the kernel alone);
- ``rtf_1``, ``rtf_5``, ``rtf_20``: real-time factors (sim time / wall time) of
  1, 5 and 20 drones flying the stand-in of the paper's mission
  (:mod:`agri_sim.mission`) under the sim's hover-and-track law, with the
  default disturbances (3 m/s wind, gusts to 5 m/s, drag, random d_v, d_omega);
- ``rtf_5_cpu``, ``rtf_20_cpu``: the same against this process's CPU time, which a
  loaded machine (see ``loadavg_1min``, at start and end) disturbs much less;
- ``step_cpu_us``: CPU time (best of 3) of one ``FleetSim.step_array`` (10 RK4
  substeps, default disturbances, hover command) for 1, 5 and 20 drones, and
  ``step_cost_ratio_20_to_1`` / ``_5_to_1`` (issue #5: 20 drones should cost
  about what one does);
- ``formation_mission``: the formation's default plan of the paper's sim field
  (agri_planner + agri_formation, when installed) flown by 5 drones with the PD
  law: per-drone valve-open time and sprayed fraction, their mean (target 40 %),
  the flow that gives 40 %, its real-time factor;
- ``mission_s``, ``sprayed_fraction_5`` (liquid used / tank, on the stand-in),
  ``max_track_error_m_5`` (horizontal, passes only, sampled at 10 Hz; the PD
  law, not the SMC),
  ``cold_start_s`` (a fresh process: import + first FleetSim, kernels loaded
  from numba's on-disk cache; the very first run after a change compiles),
  ``node_step_us_*``: sim_node's own Python per lockstep step (decode the fleet
  command, step, encode and publish the states and /clock), in-process with DDS
  discovery off (ROS is only used for these three numbers),
  the targets and whether they are met.
Targets (issue #5): rtf_5 >= 200, rtf_20 >= 100.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from agri_common.vehicle import VehicleParams
from agri_sim.disturbance import GUST_MODELS, DisturbanceConfig
from agri_sim.dynamics import NC
from agri_sim.fleet import FleetSim
from agri_sim.flight import fly_hover_track
from agri_sim.mission import default_homes_m, mission_trajectories
from agri_sim.spray import flow_for_fraction_l_per_min

TARGET_RTF_5 = 200.0
TARGET_RTF_20 = 100.0
ERROR_EVERY = 10


def fly_mission(n: int, seed: int = 1) -> dict[str, float]:
    """Fly the stand-in mission with ``n`` drones; wall time of the stepping loop only."""
    vehicle = VehicleParams()
    log = fly_hover_track(mission_trajectories(n), vehicle, DisturbanceConfig(seed=seed), error_every=ERROR_EVERY)
    return {
        "rtf": log.mission_s / log.wall_s, "rtf_cpu": log.mission_s / log.cpu_s,
        "wall_s": log.wall_s, "mission_s": log.mission_s, "construct_s": log.construct_s,
        "sprayed_fraction": float(np.mean(log.tank_used_l)) / vehicle.tank_volume_l,
        "max_track_error_m": log.max_track_error_m, "all_landed": float(log.all_landed),
    }


def step_cost_us(n: int, steps: int = 3000, repeats: int = 3) -> dict[str, float]:
    """CPU time per control step (us) of ``FleetSim.step_array`` with a held hover command,
    best of ``repeats`` (the least disturbed by other processes)."""
    vehicle = VehicleParams()
    homes = default_homes_m(n)
    homes[:, 2] = 5.0
    sim = FleetSim(vehicle, DisturbanceConfig(seed=2), n, homes)
    cmd = np.zeros((n, NC))
    cmd[:, 0] = vehicle.hover_thrust_n(vehicle.initial_tank_l)
    no_hold = np.zeros(n, dtype=np.bool_)
    best = math.inf
    for _ in range(repeats):
        c0 = time.process_time()
        for _ in range(steps):
            sim.step_array(cmd, no_hold)
        best = min(best, (time.process_time() - c0) / steps * 1e6)
    return {"cpu_us": best}


def formation_mission(seed: int = 1) -> dict[str, Any] | None:
    """The formation's default plan of the paper's sim field flown with the PD law: spraying
    and timing (None when agri_planner / agri_formation are not installed)."""
    try:
        from agri_common.field import load_field
        from agri_formation.bench import _field_path
        from agri_formation.fanout import fan_out
        from agri_planner.planner import plan_leader
    except ImportError:
        return None
    field = load_field(_field_path())
    trajs = list(fan_out(plan_leader(field).trajectory, field).trajectories)
    vehicle = VehicleParams()
    log = fly_hover_track(trajs, vehicle, DisturbanceConfig(seed=seed), error_every=ERROR_EVERY)
    return {
        "mission_s": max(tr.duration_s for tr in trajs), "valve_open_s": [round(v, 2) for v in log.valve_open_s],
        "sprayed_fraction": [round(float(v) / vehicle.tank_volume_l, 4) for v in log.tank_used_l],
        "sprayed_fraction_mean": float(np.mean(log.tank_used_l)) / vehicle.tank_volume_l,
        "flow_for_40pct_l_per_min": flow_for_fraction_l_per_min(trajs, vehicle.tank_volume_l, 0.40),
        "spray_flow_l_per_min": vehicle.spray_flow_l_per_min, "rtf_5": log.mission_s / log.wall_s,
        "max_track_error_m": log.max_track_error_m, "all_landed": log.all_landed,
    }


def kernel_steps_per_s(n: int, steps: int = 2000) -> float:
    """Control steps per second with a held hover command (kernel + stepper only)."""
    vehicle = VehicleParams()
    homes = default_homes_m(n)
    homes[:, 2] = 5.0
    sim = FleetSim(vehicle, DisturbanceConfig(seed=2), n, homes)
    cmd = np.zeros((n, NC))
    cmd[:, 0] = vehicle.hover_thrust_n(vehicle.initial_tank_l)
    no_hold = np.zeros(n, dtype=np.bool_)
    start = time.perf_counter()
    for _ in range(steps):
        sim.step_array(cmd, no_hold)
    return steps / (time.perf_counter() - start)


def cold_start_s() -> float:
    """Wall time of import + first FleetSim construction in a fresh interpreter."""
    code = ("import time; t = time.perf_counter(); from agri_sim.fleet import FleetSim; "
            "from agri_sim.disturbance import DisturbanceConfig; from agri_common.vehicle import VehicleParams; "
            "FleetSim(VehicleParams(), DisturbanceConfig(), 5, [[0, 0, 0]] * 5); print(time.perf_counter() - t)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def node_step_us(n: int, transport: str) -> float | None:
    """sim_node's own cost per lockstep step (see sim_node.measure_step_cost_us), in a fresh
    process with DDS discovery off; None when ROS is not available."""
    code = f"from agri_sim.sim_node import measure_step_cost_us as m; print(m({n}, {transport!r}))"
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF"}
    try:
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env,
                             timeout=120)
    except (subprocess.CalledProcessError, subprocess.TimeoutExpired):
        return None
    return float(out.stdout.strip().splitlines()[-1])


def run() -> dict[str, Any]:
    """All measurements as one JSON-ready dict."""
    load_start = os.getloadavg()[0]
    fly_mission(1)  # warm caches and the allocator
    r1, r5, r20 = fly_mission(1), fly_mission(5), fly_mission(20)
    cost = {n: step_cost_us(n)["cpu_us"] for n in (1, 5, 20)}
    result: dict[str, Any] = {
        "step_cpu_us": {str(n): c for n, c in cost.items()},
        "step_cost_ratio_20_to_1": cost[20] / cost[1], "step_cost_ratio_5_to_1": cost[5] / cost[1],
        "steps_per_s": kernel_steps_per_s(5),
        "steps_per_s_20": kernel_steps_per_s(20),
        "rtf_1": r1["rtf"], "rtf_5": r5["rtf"], "rtf_20": r20["rtf"],
        "rtf_5_cpu": r5["rtf_cpu"], "rtf_20_cpu": r20["rtf_cpu"],
        "mission_s": r5["mission_s"], "sprayed_fraction_5": r5["sprayed_fraction"],
        "max_track_error_m_5": r5["max_track_error_m"], "all_landed_5": bool(r5["all_landed"]),
        "cold_start_s": cold_start_s(), "formation_mission": formation_mission(),
        "node_step_us_5_fleet": node_step_us(5, "fleet"), "node_step_us_5_both": node_step_us(5, "both"),
        "node_step_us_20_fleet": node_step_us(20, "fleet"), "control_rate_hz": 100.0, "integration_rate_hz": 1000.0,
        "target_rtf_5": TARGET_RTF_5, "target_rtf_20": TARGET_RTF_20,
        "python": platform.python_version(), "machine": platform.machine(),
        "loadavg_1min": [load_start, os.getloadavg()[0]], "cpu_count": os.cpu_count(),
    }
    result["meets_targets"] = bool(result["rtf_5"] >= TARGET_RTF_5 and result["rtf_20"] >= TARGET_RTF_20)
    return result


def plot_mission(path: Path, n: int = 5, seed: int = 1, gust_model: str = "one_minus_cos") -> None:
    """PNG of one untimed run: tracks against the references, wind at drone 0, tank levels."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    trajs = mission_trajectories(n)
    log = fly_hover_track(trajs, VehicleParams(), DisturbanceConfig(seed=seed, gust_model=gust_model),
                          error_every=ERROR_EVERY, record=True)
    p = log.positions_m
    t_s = np.arange(p.shape[0]) * ERROR_EVERY * 0.01
    fig, axes = plt.subplots(1, 3, figsize=(16, 5))
    for i in range(n):
        axes[0].plot(trajs[i].position_m[:, 0], trajs[i].position_m[:, 1], "k--", lw=0.6)
        axes[0].plot(p[:, i, 0], p[:, i, 1], lw=1.2, label=f"drone {i}")
    axes[0].add_patch(plt.Rectangle((0, 0), 150, 90, fill=False, color="g"))
    axes[0].set(xlabel="x east (m)", ylabel="y north (m)", title="tracks (dashed: reference)", aspect="equal")
    axes[0].legend(fontsize=7)
    axes[1].plot(t_s, log.wind_speed_mps[:, 0])
    axes[1].axhline(3.0, color="k", lw=0.5)
    axes[1].axhline(5.0, color="r", lw=0.5)
    axes[1].set(xlabel="t (s)", ylabel="wind speed at drone 0 (m/s)",
                title=f"steady 3 m/s + gusts to 5 m/s ({gust_model})")
    axes[2].plot(t_s, log.tank_l)
    axes[2].set(xlabel="t (s)", ylabel="tank (L)", title="tank levels (valve open on the passes)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    """CLI entry: ``python -m agri_sim.bench --json OUT``."""
    parser = argparse.ArgumentParser(prog="agri bench sim", description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, required=True, help="where to write the results")
    parser.add_argument("--plot", type=Path, default=None, help="also draw one run of the mission (PNG)")
    parser.add_argument("--gust-model", choices=GUST_MODELS, default="one_minus_cos", help="gusts of the plotted run")
    args = parser.parse_args(argv)
    result = run()
    if args.plot is not None:
        plot_mission(args.plot, gust_model=args.gust_model)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    print(
        f"sim bench: {result['steps_per_s']:.0f} steps/s (5 drones), rtf_1 {result['rtf_1']:.0f}, "
        f"rtf_5 {result['rtf_5']:.0f} (target {TARGET_RTF_5:.0f}), rtf_20 {result['rtf_20']:.0f} "
        f"(target {TARGET_RTF_20:.0f}); sprayed {100 * result['sprayed_fraction_5']:.0f} % of the tank; "
        f"-> {args.json}"
    )
    return 0 if result["meets_targets"] else 1


if __name__ == "__main__":
    sys.exit(main())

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
- ``mission_s``, ``sprayed_fraction_5`` (liquid used / tank),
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
import os
import platform
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from agri_common.types import FloatArray, Phase
from agri_common.vehicle import VehicleParams
from agri_sim import kernels
from agri_sim.disturbance import DisturbanceConfig
from agri_sim.dynamics import NC
from agri_sim.fleet import FleetSim
from agri_sim.mission import default_homes_m, mission_trajectories, sample_references

TARGET_RTF_5 = 200.0
TARGET_RTF_20 = 100.0
ERROR_EVERY = 10


def fly_mission(n: int, seed: int = 1) -> dict[str, float]:
    """Fly the stand-in mission with ``n`` drones; wall time of the stepping loop only."""
    vehicle = VehicleParams()
    trajs = mission_trajectories(n)
    t0 = time.perf_counter()
    sim = FleetSim(vehicle, DisturbanceConfig(seed=seed), n, default_homes_m(n))
    construct_s = time.perf_counter() - t0
    dt = sim.config.control_dt_s
    mission_s = max(tr.duration_s for tr in trajs) + 5.0
    k_total = round(mission_s / dt)
    t_grid: FloatArray = np.arange(k_total, dtype=np.float64) * dt
    ref, spray = sample_references(trajs, t_grid)
    gains = sim.config.hold_gains.vector()
    P = np.ascontiguousarray(sim.params.vector)
    cmd = np.zeros((n, NC))
    att = np.zeros((n, 3))
    no_hold = np.zeros(n, dtype=np.bool_)
    err = np.zeros(n)
    phases = np.stack([tr.phase[np.clip(np.searchsorted(tr.t_s, t_grid, side="right") - 1, 0, tr.n - 1)]
                       for tr in trajs], axis=1)
    passes = phases == int(Phase.SPRAY)
    start = time.perf_counter()
    cpu_start = time.process_time()
    for k in range(k_total):
        x = sim.state_array(copy=False)
        kernels.hover_track(x, sim.landed, ref[k], gains, P, cmd, att)
        cmd[:, 4] = spray[k]
        if k % ERROR_EVERY == 0:  # the metric, sampled at 10 Hz to keep it out of the timing
            e = np.hypot(x[:, 0] - ref[k, :, 0], x[:, 1] - ref[k, :, 1])
            np.maximum(err, np.where(passes[k], e, 0.0), out=err)
        sim.step_array(cmd, no_hold)
    wall = time.perf_counter() - start
    cpu = time.process_time() - cpu_start
    used = float(np.mean(vehicle.initial_tank_l - sim.tank_l()))
    return {
        "rtf": k_total * dt / wall, "rtf_cpu": k_total * dt / cpu,
        "wall_s": wall, "mission_s": k_total * dt, "construct_s": construct_s,
        "sprayed_fraction": used / vehicle.tank_volume_l, "max_track_error_m": float(err.max()),
        "all_landed": float(np.all(sim.landed)),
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
    result: dict[str, Any] = {
        "steps_per_s": kernel_steps_per_s(5),
        "steps_per_s_20": kernel_steps_per_s(20),
        "rtf_1": r1["rtf"], "rtf_5": r5["rtf"], "rtf_20": r20["rtf"],
        "rtf_5_cpu": r5["rtf_cpu"], "rtf_20_cpu": r20["rtf_cpu"],
        "mission_s": r5["mission_s"], "sprayed_fraction_5": r5["sprayed_fraction"],
        "max_track_error_m_5": r5["max_track_error_m"], "all_landed_5": bool(r5["all_landed"]),
        "cold_start_s": cold_start_s(),
        "node_step_us_5_fleet": node_step_us(5, "fleet"), "node_step_us_5_both": node_step_us(5, "both"),
        "node_step_us_20_fleet": node_step_us(20, "fleet"), "control_rate_hz": 100.0, "integration_rate_hz": 1000.0,
        "target_rtf_5": TARGET_RTF_5, "target_rtf_20": TARGET_RTF_20,
        "python": platform.python_version(), "machine": platform.machine(),
        "loadavg_1min": [load_start, os.getloadavg()[0]], "cpu_count": os.cpu_count(),
    }
    result["meets_targets"] = bool(result["rtf_5"] >= TARGET_RTF_5 and result["rtf_20"] >= TARGET_RTF_20)
    return result


def plot_mission(path: Path, n: int = 5, seed: int = 1) -> None:
    """PNG of one untimed run: tracks against the references, wind at drone 0, tank levels."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    vehicle = VehicleParams()
    trajs = mission_trajectories(n)
    sim = FleetSim(vehicle, DisturbanceConfig(seed=seed), n, default_homes_m(n))
    dt = sim.config.control_dt_s
    k_total = round((max(tr.duration_s for tr in trajs) + 5.0) / dt)
    t_grid: FloatArray = np.arange(k_total, dtype=np.float64) * dt
    ref, spray = sample_references(trajs, t_grid)
    gains, P = sim.config.hold_gains.vector(), np.ascontiguousarray(sim.params.vector)
    cmd, att, no_hold = np.zeros((n, NC)), np.zeros((n, 3)), np.zeros(n, dtype=np.bool_)
    pos, wind, tank = [], [], []
    for k in range(k_total):
        x = sim.state_array(copy=False)
        if k % ERROR_EVERY == 0:
            pos.append(x[:, 0:3].copy())
            wind.append(float(np.linalg.norm(sim.wind_mps()[0])))
            tank.append(sim.tank_l())
        kernels.hover_track(x, sim.landed, ref[k], gains, P, cmd, att)
        cmd[:, 4] = spray[k]
        sim.step_array(cmd, no_hold)
    p, t_s = np.array(pos), t_grid[::ERROR_EVERY]
    fig, axes = plt.subplots(1, 3, figsize=(16, 5))
    for i in range(n):
        axes[0].plot(trajs[i].position_m[:, 0], trajs[i].position_m[:, 1], "k--", lw=0.6)
        axes[0].plot(p[:, i, 0], p[:, i, 1], lw=1.2, label=f"drone {i}")
    axes[0].add_patch(plt.Rectangle((0, 0), 150, 90, fill=False, color="g"))
    axes[0].set(xlabel="x east (m)", ylabel="y north (m)", title="tracks (dashed: reference)", aspect="equal")
    axes[0].legend(fontsize=7)
    axes[1].plot(t_s, wind)
    axes[1].axhline(3.0, color="k", lw=0.5)
    axes[1].axhline(5.0, color="r", lw=0.5)
    axes[1].set(xlabel="t (s)", ylabel="wind speed at drone 0 (m/s)", title="steady 3 m/s + 1-cos gusts to 5 m/s")
    axes[2].plot(t_s, np.array(tank))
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
    args = parser.parse_args(argv)
    result = run()
    if args.plot is not None:
        plot_mission(args.plot)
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

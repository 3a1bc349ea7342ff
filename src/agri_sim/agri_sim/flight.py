"""Fly references with the sim's own hover-and-track law, the fast way (no ROS, no
per-drone Python): one :func:`agri_sim.kernels.hover_track` call and one
:meth:`FleetSim.step_array` per control step. Used by the benchmark, its plot and
the default-scenario spray test.

The valve follows each reference's spray flag at the state's time (off once the
reference has ended). The tracking error is sampled every ``error_every`` steps,
horizontal, on the SPRAY samples only (the PD law, not the SMC).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from agri_common.trajectory import Trajectory
from agri_common.types import FloatArray, Phase
from agri_common.vehicle import VehicleParams
from agri_sim import kernels
from agri_sim.disturbance import DisturbanceConfig
from agri_sim.dynamics import NC
from agri_sim.fleet import FleetSim
from agri_sim.mission import sample_references


@dataclass(frozen=True)
class FlightLog:
    """What one hover-and-track flight gave.

    Attributes:
        mission_s: sim time flown (s).
        wall_s, cpu_s: wall and process CPU time of the stepping loop (s).
        construct_s: FleetSim construction (s).
        tank_used_l: (n,) liquid sprayed per drone (L).
        valve_open_s: (n,) time the valve was commanded open per drone (s).
        max_track_error_m: largest horizontal error on the passes (m).
        all_landed: every drone on the ground at the end.
        samples: (K / error_every, n, 3) positions, (.., n) wind speed and (.., n) tank, for plots.
    """

    mission_s: float
    wall_s: float
    cpu_s: float
    construct_s: float
    tank_used_l: FloatArray
    valve_open_s: FloatArray
    max_track_error_m: float
    all_landed: bool
    positions_m: FloatArray
    wind_speed_mps: FloatArray
    tank_l: FloatArray


def fly_hover_track(
    trajectories: Sequence[Trajectory], vehicle: VehicleParams, disturbance: DisturbanceConfig, *,
    extra_s: float = 5.0, error_every: int = 10, record: bool = False,
) -> FlightLog:
    """Fly every reference from its first sample (homes and yaws from the references)."""
    n = len(trajectories)
    homes = np.array([tr.position_m[0] for tr in trajectories])
    t0 = time.perf_counter()
    sim = FleetSim(vehicle, disturbance, n, homes, initial_yaw_rad=np.array([tr.yaw_rad[0] for tr in trajectories]))
    construct_s = time.perf_counter() - t0
    dt = sim.config.control_dt_s
    k_total = round((max(tr.duration_s for tr in trajectories) + extra_s) / dt)
    t_grid: FloatArray = np.arange(k_total, dtype=np.float64) * dt
    ref, spray = sample_references(trajectories, t_grid)
    passes = np.stack([tr.phase[np.clip(np.searchsorted(tr.t_s, t_grid, side="right") - 1, 0, tr.n - 1)]
                       for tr in trajectories], axis=1) == int(Phase.SPRAY)
    gains, P = sim.config.hold_gains.vector(), np.ascontiguousarray(sim.params.vector)
    cmd, att, no_hold, err = np.zeros((n, NC)), np.zeros((n, 3)), np.zeros(n, dtype=np.bool_), np.zeros(n)
    pos, wind, tank = [], [], []
    start, cpu_start = time.perf_counter(), time.process_time()
    for k in range(k_total):
        x = sim.state_array(copy=False)
        kernels.hover_track(x, sim.landed, ref[k], gains, P, cmd, att)
        cmd[:, 4] = spray[k]
        if k % error_every == 0:  # the metric, sampled to keep it out of the timing
            e = np.hypot(x[:, 0] - ref[k, :, 0], x[:, 1] - ref[k, :, 1])
            np.maximum(err, np.where(passes[k], e, 0.0), out=err)
            if record:
                pos.append(x[:, 0:3].copy())
                wind.append(np.linalg.norm(sim.wind_mps(), axis=1))
                tank.append(sim.tank_l())
        sim.step_array(cmd, no_hold)
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    return FlightLog(
        mission_s=k_total * dt, wall_s=wall, cpu_s=cpu, construct_s=construct_s,
        tank_used_l=vehicle.initial_tank_l - sim.tank_l(), valve_open_s=spray.sum(axis=0) * dt,
        max_track_error_m=float(err.max()), all_landed=bool(np.all(sim.landed)),
        positions_m=np.array(pos).reshape(-1, n, 3), wind_speed_mps=np.array(wind).reshape(-1, n),
        tank_l=np.array(tank).reshape(-1, n),
    )

"""Compile every numba kernel of the workspace once, after a build, so that no node
pays the compilation at start-up (numba keeps the machine code in each package's
``__pycache__``, ``cache=True``; a cached kernel loads in milliseconds).

On a fresh clone the simulator's kernels alone take tens of seconds to compile: a
``mavlink_vehicle`` or ``sim_node`` started first would be silent for that long, and
a bridge waiting for its HEARTBEAT would report the vehicle unreachable. ``./agri
build`` runs this right after colcon (``python tools/warm_numba_caches.py``).
"""

from __future__ import annotations

import sys
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import numpy as np


def _planner() -> float:
    t0 = time.perf_counter()
    import agri_planner.planner  # noqa: F401 - eager kernels: compiled or loaded at import

    return time.perf_counter() - t0


def _sim() -> float:
    from agri_common.vehicle import VehicleParams
    from agri_sim.disturbance import DisturbanceConfig
    from agri_sim.fleet import FleetSim

    t0 = time.perf_counter()
    homes = np.zeros((2, 3))
    homes[1, 0] = 6.0
    for gusts in ("one_minus_cos", "dryden"):
        FleetSim(VehicleParams(), DisturbanceConfig(seed=0, gust_model=gusts), 2, homes)  # warms up in __init__
    return time.perf_counter() - t0


def _controllers() -> float:
    from agri_common.types import DroneStateCore, Phase, ReferencePoint
    from agri_common.vehicle import VehicleParams
    from agri_smc_controller.pid import PidController
    from agri_smc_controller.smc import SmcController

    t0 = time.perf_counter()
    state = DroneStateCore(position_m=np.zeros(3), velocity_mps=np.zeros(3), attitude_rad=np.zeros(3),
                           body_rate_radps=np.zeros(3), mass_kg=VehicleParams().dry_mass_kg)
    ref = ReferencePoint(position_m=np.array([0.0, 0.0, 1.0]), phase=Phase.TAKEOFF)
    for ctrl in (SmcController(), PidController()):
        ctrl.update(0.0, state, ref)
    return time.perf_counter() - t0


def _formation() -> float:
    from agri_formation.fanout import warm_up

    return float(warm_up())


def _sim_and_controllers() -> list[tuple[str, float]]:
    return [("sim", _sim()), ("controllers", _controllers())]


def main() -> int:
    """Warm each package's kernels in two processes of about equal length (fresh clone here: sim
    54 s + controllers 13 s, planner 21 s + formation 46 s); print the seconds each took."""
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn")) as pool:
        other = pool.submit(_sim_and_controllers)
        steps = [("planner", _planner()), ("formation", _formation())]
        steps += other.result()
    print(", ".join(f"{name} {s:.1f} s" for name, s in steps) + f"; {time.perf_counter() - t0:.1f} s wall")
    return 0


if __name__ == "__main__":
    sys.exit(main())

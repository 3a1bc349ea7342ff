"""The spray flow that makes a mission use a given fraction of the tank.

``VehicleParams.spray_flow_l_per_min`` (2.69 L/min) comes from this with the
formation's default plan of the paper's simulation field (agri_planner's
``plan_leader`` + agri_formation's ``fan_out``, 5 drones, mission 234 s): the
valve is open 133-151 s per drone (section control closes it over sprayed
strips), 142.8 s on average, and 40 % of a 16 L tank over 142.8 s is 2.69 L/min.
``test_spray_flow.py`` recomputes it from the formation's output and flies it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from agri_common.trajectory import Trajectory
from agri_sim.errors import SimConfigError


def valve_open_s(trajectory: Trajectory) -> float:
    """Time (s) the reference holds the valve open (each sample's flag until the next sample)."""
    dt = np.diff(trajectory.t_s)
    return float(np.sum(dt[trajectory.spray[:-1]]))


def flow_for_fraction_l_per_min(trajectories: Sequence[Trajectory], tank_l: float, fraction: float) -> float:
    """Flow (L/min) with which the fleet's mean drone sprays ``fraction`` of ``tank_l`` over the references."""
    if not trajectories:
        raise SimConfigError("flow_for_fraction_l_per_min needs at least one trajectory")
    mean_open_s = float(np.mean([valve_open_s(tr) for tr in trajectories]))
    if not (mean_open_s > 0.0 and tank_l > 0.0 and 0.0 < fraction <= 1.0):
        raise SimConfigError(f"no flow for valve-open {mean_open_s} s, tank {tank_l} L, fraction {fraction}")
    return 60.0 * fraction * tank_l / mean_open_s

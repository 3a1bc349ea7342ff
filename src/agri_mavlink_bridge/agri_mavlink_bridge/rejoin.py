"""Where a drone stopped against its reference, for the fleet hold's rejoin (pure geometry, ENU).

A drone whose link dropped stops where it was while the rest of the fleet slows to a stop a few
metres further on. Flying straight to its stopped reference would cut across the others' lanes
(and, next to a keep-out, across the keep-out); instead it reports how far behind its reference
it stopped, in reference seconds, and mission_node rewinds the whole fleet along its paths by
that much (:mod:`agri_bringup.fleet_hold`).
"""

from __future__ import annotations

import numpy as np

from agri_common.trajectory import Trajectory
from agri_common.types import FloatArray

REJOIN_RADIUS_M = 2.0
"""In a fleet hold, a drone farther than this from its (stopped) reference does not fly to it in a straight
line: it holds where it is until the fleet's reference is rewound to it."""
MIN_REJOIN_LAG_S = 0.2
"""Below this lag a drone flies to its stopped reference; mission_node's supervisor rewinds for no less
(agri_bringup.fleet_hold.HoldConfig.min_rewind_s defaults to this)."""
REJOIN_SEARCH_S = 60.0
"""How far back along its reference (reference s) a stopped drone's nearest point is looked for."""


def distance_to_reference_m(traj: Trajectory, tau_s: float, position_m: FloatArray) -> float:
    """Distance from ``position_m`` to the reference point at reference time ``tau_s`` (m)."""
    return float(np.linalg.norm(traj.sample(tau_s).position_m - position_m))


def rejoin_lag_s(traj: Trajectory, tau_s: float, position_m: FloatArray) -> float:
    """How many reference seconds before ``tau_s`` the reference passes nearest ``position_m`` (searched
    over :data:`REJOIN_SEARCH_S`); 0 within :data:`REJOIN_RADIUS_M` of the point at ``tau_s``."""
    if distance_to_reference_m(traj, tau_s, position_m) <= REJOIN_RADIUS_M:
        return 0.0
    lo, hi = np.searchsorted(traj.t_s, [tau_s - REJOIN_SEARCH_S, tau_s], side="left")
    if hi <= lo:
        return 0.0
    k = int(lo) + int(np.argmin(np.linalg.norm(traj.position_m[lo:hi] - position_m, axis=1)))
    return max(tau_s - float(traj.t_s[k]), 0.0)

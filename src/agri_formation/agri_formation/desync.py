"""How robust a plan's separation is to one drone running late (ROS-free, numpy).

The formation guarantees the minimum separation at *equal* reference time. A drone that stops
(a radio drop) while the others slow down along their paths is out of step by a second or two.
For every ordered pair (late, other) and every shift s in [0, max_shift_s], this takes
min_k |p_late(k) - p_other(k + s)| over the samples where both are airborne (take-off and
landing excluded), and keeps, per phase of the late drone's sample, the smallest distance.
Lanes separated in space keep their spacing at any shift; legs flown in trail drop to ~0 m.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agri_common.types import FloatArray, Phase, UInt8Array


@dataclass(frozen=True)
class DesyncClosest:
    """The closest approach in one phase when one drone runs late."""

    distance_m: float
    late_drone: int
    other_drone: int
    late_by_s: float


def desync_separation(positions_m: FloatArray, phase: UInt8Array, dt_s: float, max_shift_s: float,
                      step_s: float = 0.05) -> dict[Phase, DesyncClosest]:
    """Per phase, the closest approach of two drones of ``positions_m`` ((n, N, >=2), one time grid of
    period ``dt_s``, ``phase`` (N,)) when one of them runs up to ``max_shift_s`` late (horizontal)."""
    n, n_s = positions_m.shape[0], positions_m.shape[1]
    xy = positions_m[..., :2]
    air = (phase != int(Phase.TAKEOFF)) & (phase != int(Phase.LANDING))
    worst: dict[Phase, DesyncClosest] = {}
    stride = max(round(step_s / dt_s), 1)
    phases = [(Phase(int(v)), phase == v) for v in np.unique(phase[air])]
    for shift in range(0, min(round(max_shift_s / dt_s), n_s - 1) + 1, stride):
        ok = air[: n_s - shift] & air[shift:]
        if not np.any(ok):
            continue
        for late in range(n):
            for other in range(n):
                if late == other:
                    continue
                d = np.linalg.norm(xy[late, : n_s - shift] - xy[other, shift:], axis=1)
                for ph, in_phase in phases:  # the phase of the late drone's sample
                    sel = ok & in_phase[: n_s - shift]
                    if not np.any(sel):
                        continue
                    k = int(np.argmin(np.where(sel, d, np.inf)))
                    if d[k] < worst.get(ph, DesyncClosest(np.inf, -1, -1, 0.0)).distance_m:
                        worst[ph] = DesyncClosest(float(d[k]), late, other, shift * dt_s)
    return worst

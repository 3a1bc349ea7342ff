"""Straight APF legs, generated for many legs at once (see :mod:`agri_planner.apf`).

A leg that stays outside every barrier band feels only the attraction, whose direction
is constant along the straight line to its target, so its fixed-step APF path is the
points ``start + j * delta * u`` (``u`` the unit direction) up to the goal tolerance,
then the target itself. :func:`straight_legs` builds those points for all such legs
in one compiled pass (:mod:`agri_planner.path_kernels`); :func:`segments_clear_of_bands`
says which legs they are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agri_common.types import BoolArray, FloatArray, IntArray
from agri_planner import path_kernels
from agri_planner.apf_fields import ApfConfig, ApfResult


@dataclass(frozen=True)
class ApfChain:
    """The APF path through a sequence of targets (M, 2).

    Attributes:
        path_xy_m: (P, 2) polyline from the first target through every leg planned (m);
            a reached leg ends exactly at its target, where the next leg starts.
        leg_index: (P - 1,) the leg ``k`` (target ``k`` -> ``k + 1``) of each segment.
        failed_leg: the first leg whose target was not reached (the path stops at its
            start), or -1 when every target was reached.
        failure: that leg's :class:`ApfResult`, or None.
    """

    path_xy_m: FloatArray
    leg_index: IntArray
    failed_leg: int = -1
    failure: ApfResult | None = None

    @property
    def reached(self) -> bool:
        """Every target was reached."""
        return self.failed_leg < 0


def segments_clear_of_bands(
    starts_xy_m: FloatArray, ends_xy_m: FloatArray, obs: FloatArray, rho0_m: float
) -> BoolArray:
    """(L,) True where segment start -> end stays outside every barrier band (one compiled pass)."""
    a = np.ascontiguousarray(starts_xy_m, dtype=np.float64).reshape(-1, 2)
    b = np.ascontiguousarray(ends_xy_m, dtype=np.float64).reshape(-1, 2)
    return path_kernels.segments_clear(a, b, np.ascontiguousarray(obs, dtype=np.float64).reshape(-1, 3), rho0_m)


def straight_legs(
    starts_xy_m: FloatArray, goals_xy_m: FloatArray, cfg: ApfConfig
) -> tuple[FloatArray, IntArray, IntArray]:
    """The fixed-step APF points of straight legs (L, 2) -> (L, 2), all at once.

    Returns ``(points, counts, steps)``: ``points`` (sum(counts), 2) are every leg's
    points after its start, leg after leg (the steps of ``delta``, then the goal unless
    the last step lands on it exactly); ``counts`` (L,) how many belong to each leg;
    ``steps`` (L,) the number of ``delta`` steps of each leg (its iterations).
    """
    a = np.ascontiguousarray(starts_xy_m, dtype=np.float64).reshape(-1, 2)
    b = np.ascontiguousarray(goals_xy_m, dtype=np.float64).reshape(-1, 2)
    return path_kernels.straight_leg_points(a, b, cfg.delta_m, cfg.goal_tolerance_m)

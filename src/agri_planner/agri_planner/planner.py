"""The leader plan: route, path between the route targets, time law.

``plan_leader(field, config)`` builds the boustrophedon route
(:mod:`agri_planner.route`), joins consecutive targets with the selected method
(improved APF, classic APF or the A* baseline) around the keep-outs, and
time-parameterises the result (:mod:`agri_planner.timelaw`) into the leader
:class:`~agri_common.trajectory.Trajectory` (drone_id LEADER_ID, SPRAY on passes, TURN
on turns), starting at the first pass start.

Obstacle contract: the plan keeps ONLY THE LEADER clear of every keep-out, that is of
R0 + ``field.keepout_margin_m``. The planners see each keep-out grown by
``planning_buffer_m`` more, which absorbs the time law's smoothing; the sampled
trajectory is checked against the keep-outs themselves (``keepout_entries``). The
formation stage deforms each follower's path around the keep-outs.

Targets: a turn or pass target inside a (grown) keep-out or its APF barrier band is
skipped (the path aims at the next one), for every method alike. A first target inside
a keep-out is a start inside a keep-out, and a last one an unreachable target: both
raise :class:`PlannerError`, as does any target the method does not reach, and a path
that leaves the field plus ``turn_margin_m``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from agri_common.field import Field
from agri_common.trajectory import LEADER_ID, Trajectory
from agri_common.types import FloatArray, IntArray
from agri_planner import path_kernels
from agri_planner.apf import ApfConfig, ApfMethod, plan_apf_chain
from agri_planner.astar import build_grid, plan_astar
from agri_planner.errors import PlannerConfigError, PlannerError
from agri_planner.route import Route, RouteConfig, build_route, path_within, route_excursion_m
from agri_planner.timelaw import SmoothPath, TimeLawConfig, time_law


class Method(Enum):
    """Path method between route targets (the planner_node ``method`` parameter)."""

    APF = "apf"
    APF_CLASSIC = "apf_classic"
    ASTAR = "astar"

    @classmethod
    def parse(cls, text: str) -> Method:
        """Method from its name; raises PlannerConfigError naming the valid ones."""
        try:
            return cls(text)
        except ValueError as exc:
            names = ", ".join(m.value for m in cls)
            raise PlannerConfigError(f"method must be one of {names}, got {text!r}") from exc


@dataclass(frozen=True)
class PlannerConfig:
    """Everything the leader plan depends on besides the field.

    Attributes:
        route: coverage-route options (drones, spray radius, pass angle, turns).
        apf: APF gains (Table 1) and stepping.
        time_law: speed, acceleration, sampling, altitude.
        method: path method between route targets.
        planning_buffer_m: extra growth of every keep-out seen by the planners (m).
        astar_cell_m: A* grid cell (m).
    """

    route: RouteConfig = field(default_factory=RouteConfig)
    apf: ApfConfig = field(default_factory=ApfConfig)
    time_law: TimeLawConfig = field(default_factory=TimeLawConfig)
    method: Method = Method.APF
    planning_buffer_m: float = 0.3
    astar_cell_m: float = 0.5

    def __post_init__(self) -> None:
        if not (math.isfinite(self.planning_buffer_m) and self.planning_buffer_m >= 0):
            raise PlannerConfigError(f"planning_buffer_m must be finite and >= 0, got {self.planning_buffer_m!r}")
        if not (math.isfinite(self.astar_cell_m) and self.astar_cell_m > 0):
            raise PlannerConfigError(f"astar_cell_m must be finite and > 0, got {self.astar_cell_m!r}")
        if not isinstance(self.method, Method):
            raise PlannerConfigError(f"method must be a Method, got {self.method!r}")


@dataclass(frozen=True)
class Plan:
    """A leader plan and its figures.

    Attributes:
        trajectory: the leader trajectory (drone_id LEADER_ID).
        route: the route whose targets it visits.
        targets_xy_m: (T, 2) the route targets visited (those outside the keep-outs), in order (m).
        path_xy_m: (M, 2) geometric path before the time law (m).
        smooth: the smoothed path the time law parameterised.
        method: the method used.
        planning_time_s: wall time of the whole plan, time law included (s).
        keepout_entries: entries of the sampled trajectory into a keep-out (R0 + margin).
        min_clearance_m: least distance of the trajectory to a keep-out surface (m).
        skipped_targets: route targets skipped because they lie in a keep-out.
    """

    trajectory: Trajectory
    route: Route
    targets_xy_m: FloatArray
    path_xy_m: FloatArray
    smooth: SmoothPath
    method: Method
    planning_time_s: float
    keepout_entries: int
    min_clearance_m: float
    skipped_targets: int

    @property
    def path_length_m(self) -> float:
        """Length of the trajectory's polyline (m)."""
        return self.trajectory.path_length_m()

    @property
    def max_curvature_1pm(self) -> float:
        """Largest |curvature| of the smoothed path (1/m)."""
        return float(np.max(np.abs(self.smooth.curvature_1pm)))


def planner_obstacles(fld: Field, buffer_m: float) -> FloatArray:
    """(K, 3) keep-out discs seen by the planners: R0 + margin + ``buffer_m``."""
    if not fld.obstacles:
        return np.zeros((0, 3))
    return np.array([[*ob.center_m, fld.keepout_radius_m(ob) + buffer_m] for ob in fld.obstacles])


def keepout_entries(fld: Field, xy_m: FloatArray) -> tuple[int, float]:
    """(number of entries into a keep-out, least clearance in m) of points (N, 2).

    An entry is a point inside a keep-out (R0 + margin) whose predecessor in the sequence
    is not inside that keep-out (one compiled pass, :func:`agri_planner.path_kernels.keepout_scan`).
    """
    if not fld.obstacles:
        return 0, math.inf
    obs = np.array([[*ob.center_m, fld.keepout_radius_m(ob)] for ob in fld.obstacles])
    pts = np.asarray(xy_m, dtype=np.float64)  # any strides: no copy of a column slice
    if pts.flags.writeable:
        pts = pts.view()
        pts.setflags(write=False)  # the kernel takes read-only arrays (a trajectory's are)
    entries, best = path_kernels.keepout_scan(obs, pts)
    return int(entries), float(best)


def _filter_targets(
    fld: Field, route: Route, obs: FloatArray, band_m: float
) -> tuple[FloatArray, list[int], int]:
    """Kept targets, the leg kind index of each kept leg, and the skipped count.

    An intermediate target is kept when it lies ``band_m`` or more outside every grown
    keep-out: inside the APF's barrier band the barrier holds the path off the target
    (the attraction vanishes at the target), so such a target cannot be reached.
    """
    tg = route.targets_xy_m
    if obs.shape[0]:
        d = np.min(np.hypot(tg[:, None, 0] - obs[:, 0], tg[:, None, 1] - obs[:, 1]) - obs[:, 2], axis=1)
    else:
        d = np.full(len(tg), np.inf)
    if d[0] <= 0:
        raise PlannerError(
            f"{fld.source}: the start ({tg[0, 0]:.2f}, {tg[0, 1]:.2f}) is inside a keep-out "
            "(try another pass angle)"
        )
    if d[-1] <= 0:
        raise PlannerError(
            f"{fld.source}: the last target ({tg[-1, 0]:.2f}, {tg[-1, 1]:.2f}) is inside a keep-out: unreachable"
        )
    ok = d >= band_m
    ok[0], ok[-1] = True, True
    keep = np.flatnonzero(ok)
    # A kept leg i -> j takes the kind of the last original leg before j (a pass stays a pass).
    return tg[keep], [int(j) - 1 for j in keep[1:]], int(len(tg) - len(keep))


def plan_leader(fld: Field, config: PlannerConfig | None = None, plan_id: int = 0) -> Plan:
    """Plan the leader trajectory over ``fld`` (see the module docstring).

    Raises:
        PlannerError: start inside a keep-out, unreachable target, turns or path outside
            the field plus margin.
    """
    cfg = config or PlannerConfig()
    t0 = time.perf_counter()
    route = build_route(fld, cfg.route)
    obs = planner_obstacles(fld, cfg.planning_buffer_m)
    targets, kind_idx, skipped = _filter_targets(fld, route, obs, cfg.apf.rho0_m + cfg.apf.goal_tolerance_m)
    grid = None
    if cfg.method is Method.ASTAR:
        region = fld.boundary.buffer(cfg.route.turn_margin_m + cfg.astar_cell_m)
        grid = build_grid(region, obs, cfg.astar_cell_m)
    apf_method = ApfMethod.CLASSIC if cfg.method is Method.APF_CLASSIC else ApfMethod.IMPROVED
    leg_index: IntArray
    if grid is not None:
        legs = [plan_astar(targets[k], targets[k + 1], grid) for k in range(len(targets) - 1)]
        path = np.concatenate([targets[:1], *(seg[1:] for seg in legs)])
        leg_index = np.repeat(np.arange(len(legs)), [len(seg) - 1 for seg in legs])
    else:
        chain = plan_apf_chain(targets, obs, cfg.apf, apf_method)
        if chain.failure is not None:
            b = targets[chain.failed_leg + 1]
            raise PlannerError(
                f"{fld.source}: target ({b[0]:.2f}, {b[1]:.2f}) is unreachable with {cfg.method.value} "
                f"({chain.failure.exit_reason.value} after {chain.failure.iterations} steps)"
            )
        path, leg_index = chain.path_xy_m, chain.leg_index
    kinds = np.array([int(route.leg_kinds[j]) for j in kind_idx], dtype=np.uint8)
    phase = kinds[leg_index]
    if not path_within(fld, path, cfg.route.turn_margin_m):
        excursion = route_excursion_m(fld, path)
        raise PlannerError(
            f"{fld.source}: the path goes {excursion:.1f} m outside the field, more than turn_margin_m "
            f"{cfg.route.turn_margin_m:.1f} m"
        )
    traj, smooth = time_law(path, phase, cfg.time_law, drone_id=LEADER_ID, plan_id=plan_id)
    planning_time_s = time.perf_counter() - t0
    entries, clearance = keepout_entries(fld, traj.position_m[:, :2])
    return Plan(traj, route, targets, path, smooth, cfg.method, planning_time_s, entries, clearance, skipped)

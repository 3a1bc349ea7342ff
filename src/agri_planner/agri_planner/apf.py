"""Improved artificial potential field (APF) with the loop force, and the classic APF.

This is the paper's §2 read as in ``shared/paper/NOTES.md``. Plane: local ENU x, y (m).
Obstacles are discs given as an ``(K, 3)`` array of rows ``(x_m, y_m, radius_m)``; the
radius is the *keep-out* radius the path must stay out of (the caller inflates the
physical R0 by its margins; see :mod:`agri_planner.route` for the obstacle contract).

Potentials and forces (``d = l - R`` is the distance to the keep-out surface, ``l`` the
distance to its centre, ``n`` the unit vector away from the centre):

- repulsive barrier ``U_po = b [(d/rho0)^2 - 2 ln(d/rho0) - 1]`` for ``0 < d <= rho0``,
  0 beyond, +inf on and inside the surface; force ``F_po = 2 b (1/d - d/rho0^2) n``
  (the exact negative gradient; C1 at ``d = rho0``);
- piecewise attraction ``U_pt = a l_t^2`` with ``a = a1`` for ``l_t <= Rp`` and ``a2``
  beyond (``l_t`` the distance to the target); force ``F_pt = -2 a (X - X_t)``;
- loop force, active inside any barrier band (``d < rho0``), in the plane of motion:
  direction ``(F_po x F_pt) x F_p`` normalised = ``sign(c) * rot90(F_p) / |F_p|`` with
  ``c = (F_po x F_pt)_z``; magnitude ``mu |F_p . F_pt| / |F_pt|``. The sense ``sign(c)``
  is taken when the path enters a band and kept for that obstacle encounter (until the
  path is clear of every band and has gained ``rho0`` on the target), so the path
  circulates one way instead of dithering. Degenerate points: when ``F_po`` is parallel
  to ``F_pt`` (``c = 0``: an obstacle straight between drone and target) the sense is
  ``ApfConfig.loop_sense`` (+1 = counter-clockwise); at a stagnation point (``F_p = 0``,
  or no progress for ``escape_window`` band steps, where the projection magnitude
  vanishes or dithers) the magnitude is floored at ``loop_floor * |F_pt|`` along the
  nearest keep-out's tangent ``sense * rot90(n)`` (``n`` its outward normal), which
  follows the wall out of a concave group. When that wall following makes no progress
  for ``reverse_window`` steps (a dead-end corner where two keep-outs overlap) the sense
  reverses, once per encounter.

Stepping: the APF is a path generator. Each step moves the point by ``delta`` (0.1 m)
along the unit resultant force. Near a surface the step shrinks to half the clearance
(``min(delta, d_min / 2)``), so a step can never cross into a keep-out even when the
barrier is weaker than the attraction (NOTES §2.1: the barrier balances a 250 pull only
2 cm from the surface). Outside every barrier band the force is the pure attraction,
whose direction is constant along the straight line to the target, so those steps are
generated in one vectorised stretch up to the next band entry: the path is exactly the
fixed-step path, without per-step Python overhead.

Stall detection: when the best distance to the target has not improved by
``stall_progress_m`` within ``stall_window`` iterations (or ``max_iterations`` is
reached) the run stops with ``reached = False``. The classic APF stalls this way in a
local minimum; the improved one circulates out of it.

Default ``mu = 1.0`` (not given in the paper): in the collinear trap the resultant then
leaves the line at 45 degrees, which escapes a disc of any radius in a few steps, while
in a plain pass-by the tangential push is no larger than the pull itself.
"""

from __future__ import annotations

import math

import numpy as np

from agri_common.types import FloatArray, IntArray
from agri_planner.apf_fields import (
    ApfConfig,
    ApfMethod,
    ApfResult,
    ExitReason,
    as_obstacle_array,
    attractive_force,
    attractive_gain,
    attractive_potential,
    loop_force,
    loop_force_xy,
    repulsive_force,
    repulsive_potential,
)
from agri_planner.apf_legs import ApfChain, segments_clear_of_bands, straight_legs
from agri_planner.errors import PlannerError

__all__ = [
    "ApfChain",
    "ApfConfig",
    "ApfMethod",
    "ApfResult",
    "ExitReason",
    "as_obstacle_array",
    "attractive_force",
    "attractive_gain",
    "attractive_potential",
    "loop_force",
    "plan_apf",
    "plan_apf_chain",
    "plan_apf_through",
    "repulsive_force",
    "repulsive_potential",
    "segments_clear_of_bands",
]


# --------------------------------------------------------------------------- stepping


def _free_run_steps(p: FloatArray, goal: FloatArray, obs: FloatArray, config: ApfConfig) -> tuple[int, bool]:
    """Whole steps along the straight line to ``goal`` before a band is entered.

    Returns ``(n, reaches)``: ``n`` steps of ``delta`` keep the point outside every band
    (or land it within the goal tolerance, ``reaches``).
    """
    to_goal = goal - p
    dist = math.hypot(to_goal[0], to_goal[1])
    u = to_goal / dist
    t_enter = math.inf
    if obs.shape[0]:
        rel = obs[:, :2] - p
        along = rel @ u
        perp2 = np.sum(rel * rel, axis=1) - along * along
        band_r = obs[:, 2] + config.rho0_m
        hit = (perp2 < band_r * band_r) & (along > 0)
        if np.any(hit):
            t = along[hit] - np.sqrt(band_r[hit] * band_r[hit] - perp2[hit])
            t_enter = float(np.min(t))
    if t_enter >= dist - config.goal_tolerance_m:
        n = max(math.ceil((dist - config.goal_tolerance_m) / config.delta_m), 0)
        return min(n, math.floor(dist / config.delta_m)), True
    return max(math.floor(t_enter / config.delta_m), 0), False


def plan_apf(
    start_xy_m: object,
    goal_xy_m: object,
    obstacles_xy_r: object,
    config: ApfConfig | None = None,
    method: ApfMethod = ApfMethod.IMPROVED,
) -> ApfResult:
    """Generate the APF path from ``start_xy_m`` to ``goal_xy_m`` around keep-out discs.

    Args:
        start_xy_m: (2,) start (m), outside every keep-out.
        goal_xy_m: (2,) target (m).
        obstacles_xy_r: (K, 3) keep-out discs ``(x_m, y_m, radius_m)``.
        config: gains and stepping (Table 1 defaults).
        method: improved (loop force) or classic APF.

    Returns:
        The polyline (ending exactly at the target when reached), the reached flag,
        the number of steps and the exit reason. It never raises for a stall: the
        caller decides what an unreached target means.

    Raises:
        PlannerError: the start is inside a keep-out, or an input is not finite.
    """
    cfg = config or ApfConfig()
    start = np.asarray(start_xy_m, dtype=np.float64).reshape(-1)
    goal = np.asarray(goal_xy_m, dtype=np.float64).reshape(-1)
    if start.shape != (2,) or goal.shape != (2,) or not (np.all(np.isfinite(start)) and np.all(np.isfinite(goal))):
        raise PlannerError(f"start and goal must be finite (2,) points, got {start!r} and {goal!r}")
    obs = as_obstacle_array(obstacles_xy_r)
    if obs.shape[0]:
        d0 = np.hypot(obs[:, 0] - start[0], obs[:, 1] - start[1]) - obs[:, 2]
        k = int(np.argmin(d0))
        if d0[k] <= 0:
            raise PlannerError(
                f"start ({start[0]:.2f}, {start[1]:.2f}) is inside the keep-out of obstacle {k} "
                f"(centre ({obs[k, 0]:.2f}, {obs[k, 1]:.2f}), radius {obs[k, 2]:.2f} m)"
            )
    return _step_loop(start, goal, obs, cfg, method is ApfMethod.IMPROVED)


def _chain_inputs(targets_xy_m: object, obstacles_xy_r: object) -> tuple[FloatArray, FloatArray]:
    tg = np.asarray(targets_xy_m, dtype=np.float64)
    if tg.ndim != 2 or tg.shape[1] != 2 or len(tg) < 2 or not np.all(np.isfinite(tg)):
        raise PlannerError(f"targets must be a finite (M >= 2, 2) array, got shape {tg.shape}")
    return tg, as_obstacle_array(obstacles_xy_r)


def _split(pts: FloatArray, counts: IntArray) -> list[FloatArray]:
    """The per-leg pieces of :func:`straight_legs` points."""
    return np.split(pts, np.cumsum(counts)[:-1]) if len(counts) else []


def plan_apf_through(
    targets_xy_m: object,
    obstacles_xy_r: object,
    config: ApfConfig | None = None,
    method: ApfMethod = ApfMethod.IMPROVED,
) -> list[ApfResult]:
    """:func:`plan_apf` for each leg of a target sequence (M, 2) -> M - 1 results.

    Legs that stay outside every barrier band are generated directly (one vectorised
    test over legs and obstacles, one vectorised generation of their points); the
    others are stepped. Each leg starts at its own target, whatever the previous leg
    reached.
    """
    cfg = config or ApfConfig()
    tg, obs = _chain_inputs(targets_xy_m, obstacles_xy_r)
    clear = segments_clear_of_bands(tg[:-1], tg[1:], obs, cfg.rho0_m)
    pts, counts, steps = straight_legs(tg[:-1][clear], tg[1:][clear], cfg)
    straight = iter(zip(_split(pts, counts), steps.tolist(), strict=True))
    out: list[ApfResult] = []
    for k in range(len(tg) - 1):
        if clear[k]:
            piece, n = next(straight)
            out.append(ApfResult(np.vstack([tg[k], piece]), True, n, ExitReason.REACHED))
        else:
            out.append(plan_apf(tg[k], tg[k + 1], obs, cfg, method))
    return out


def plan_apf_chain(
    targets_xy_m: object,
    obstacles_xy_r: object,
    config: ApfConfig | None = None,
    method: ApfMethod = ApfMethod.IMPROVED,
) -> ApfChain:
    """The APF path through a target sequence (M, 2) as one polyline.

    The same legs as :func:`plan_apf_through`, joined (each reached leg ends at its
    target, where the next starts), with the leg of each segment; it stops at the first
    leg that does not reach its target. When every leg is straight (outside every band)
    the whole polyline is generated in one vectorised pass.
    """
    cfg = config or ApfConfig()
    tg, obs = _chain_inputs(targets_xy_m, obstacles_xy_r)
    n_legs = len(tg) - 1
    clear = segments_clear_of_bands(tg[:-1], tg[1:], obs, cfg.rho0_m)
    pts, counts, _ = straight_legs(tg[:-1][clear], tg[1:][clear], cfg)
    if clear.all():
        return ApfChain(np.concatenate([tg[:1], pts]), np.repeat(np.arange(n_legs), counts))
    straight = iter(_split(pts, counts))
    pieces: list[FloatArray] = [tg[:1]]
    lengths: list[int] = []
    failed, failure = -1, None
    for k in range(n_legs):
        if clear[k]:
            piece = next(straight)
        else:
            res = plan_apf(tg[k], tg[k + 1], obs, cfg, method)
            if not res.reached:
                failed, failure = k, res
                break
            piece = res.path_xy_m[1:]
        pieces.append(piece)
        lengths.append(len(piece))
    leg_index = np.repeat(np.arange(len(lengths)), lengths)
    return ApfChain(np.concatenate(pieces), leg_index, failed, failure)


_CANDIDATE_REFRESH = 16
"""Band steps between refreshes of the nearby-obstacle set (each step moves <= delta)."""


def _step_loop(start: FloatArray, goal: FloatArray, obs: FloatArray, cfg: ApfConfig, improved: bool) -> ApfResult:
    chunks: list[FloatArray] = [start[None, :]]
    band_pts: list[tuple[float, float]] = []
    px, py = float(start[0]), float(start[1])
    gx, gy = float(goal[0]), float(goal[1])
    best = math.hypot(gx - px, gy - py)
    best_at = 0
    it = 0
    sense: int | None = None
    lock_dist = math.inf
    flipped = False
    rho, delta, b2 = cfg.rho0_m, cfg.delta_m, 2.0 * cfg.b
    inv_rho2 = 1.0 / (rho * rho)
    horizon = rho + (_CANDIDATE_REFRESH + 1) * delta
    near: list[tuple[float, float, float]] = []
    refresh = 0

    def flush() -> None:
        if band_pts:
            chunks.append(np.asarray(band_pts, dtype=np.float64))
            band_pts.clear()

    def result(reached: bool, reason: ExitReason) -> ApfResult:
        flush()
        return ApfResult(np.concatenate(chunks), reached, it, reason)

    while True:
        dist = math.hypot(gx - px, gy - py)
        if dist <= cfg.goal_tolerance_m:
            if dist > 0:
                band_pts.append((gx, gy))
            return result(True, ExitReason.REACHED)
        if it >= cfg.max_iterations:
            return result(False, ExitReason.MAX_ITERATIONS)
        if dist < best - cfg.stall_progress_m:
            best, best_at = dist, it
        elif it - best_at >= cfg.stall_window:
            return result(False, ExitReason.STALLED)
        if refresh <= 0:
            near = []
            d_all = math.inf
            if obs.shape[0]:
                d_vec = np.hypot(obs[:, 0] - px, obs[:, 1] - py) - obs[:, 2]
                d_all = float(np.min(d_vec))
                near = [tuple(row) for row in obs[d_vec < horizon].tolist()]
            if d_all >= rho:
                p = np.array([px, py])
                n, _ = _free_run_steps(p, goal, obs, cfg)
                if n > 0:
                    if dist < lock_dist - cfg.rho0_m:
                        sense = None
                    n = min(n, cfg.max_iterations - it)
                    flush()
                    steps = p + np.arange(1, n + 1)[:, None] * (delta * (goal - p) / dist)
                    chunks.append(steps)
                    px, py = float(steps[-1, 0]), float(steps[-1, 1])
                    it += n
                    continue
            refresh = _CANDIDATE_REFRESH
        refresh -= 1
        # One force step near a barrier band, over the nearby obstacles only.
        a = cfg.a1 if dist <= cfg.Rp_m else cfg.a2
        tx, ty = -2.0 * a * (px - gx), -2.0 * a * (py - gy)
        ox = oy = 0.0
        d_min = math.inf
        nx = ny = 0.0
        for cx, cy, r in near:
            dx, dy = px - cx, py - cy
            lc = math.hypot(dx, dy)
            d = lc - r
            if d < d_min:
                d_min, nx, ny = d, dx / lc, dy / lc
            if 0.0 < d < rho:
                m = b2 * (1.0 / d - d * inv_rho2) / lc
                ox += m * dx
                oy += m * dy
        fx, fy = tx + ox, ty + oy
        if improved and d_min < rho:
            if sense is None:
                lock_dist, flipped = dist, False
            elif not flipped and it - best_at >= cfg.reverse_window:
                # Wall following this way found no way out (a dead-end corner of
                # overlapping keep-outs): go round the other way, once per encounter.
                sense, flipped, best_at = -sense, True, it
            lx, ly, sense = loop_force_xy(
                (ox, oy), (tx, ty), (nx, ny), cfg, sense=sense, stalled=it - best_at >= cfg.escape_window
            )
            fx += lx
            fy += ly
        nf = math.hypot(fx, fy)
        it += 1
        if nf == 0.0:
            continue
        step = min(delta, 0.5 * d_min) / nf
        px += step * fx
        py += step * fy
        band_pts.append((px, py))

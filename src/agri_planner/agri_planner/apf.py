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
  follows the wall out of a concave group.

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
from dataclasses import dataclass, fields
from enum import Enum

import numpy as np

from agri_common.types import BoolArray, FloatArray
from agri_planner.errors import ApfConfigError, PlannerError


class ApfMethod(Enum):
    """Which APF to run."""

    IMPROVED = "apf"
    CLASSIC = "apf_classic"


class ExitReason(Enum):
    """Why :func:`plan_apf` stopped."""

    REACHED = "reached"
    STALLED = "stalled"
    MAX_ITERATIONS = "max_iterations"


@dataclass(frozen=True)
class ApfConfig:
    """APF gains and stepping options (Table 1 defaults; lengths in m).

    Attributes:
        Rp_m: formation radius, the switch between ``a1`` and ``a2`` (m).
        rho0_m: width of the repulsive band beyond the keep-out surface (m).
        b: repulsive gain.
        a1: attractive gain within ``Rp_m`` of the target.
        a2: attractive gain beyond ``Rp_m`` (``a2 > a1`` in the paper).
        delta_m: fixed step length (m).
        mu: loop-force scale (not in the paper; see the module docstring).
        loop_sense: turning sense at the collinear degenerate point (+1 CCW, -1 CW).
        loop_floor: loop-force magnitude at a stagnation point, as a multiple of ``|F_pt|``.
        escape_window: band steps without progress that make a stagnation point.
        goal_tolerance_m: the target counts as reached within this distance (m).
        stall_window: iterations without ``stall_progress_m`` of progress that end a run.
        stall_progress_m: improvement of the best distance to the target that counts (m).
        max_iterations: hard bound on the number of steps of one run.
    """

    Rp_m: float = 15.0
    rho0_m: float = 0.5
    b: float = 2.5
    a1: float = 1.5
    a2: float = 2.5
    delta_m: float = 0.1
    mu: float = 1.0
    loop_sense: int = 1
    loop_floor: float = 2.0
    escape_window: int = 30
    goal_tolerance_m: float = 0.1
    stall_window: int = 3000
    stall_progress_m: float = 0.05
    max_iterations: int = 200_000

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
                raise ApfConfigError(f"ApfConfig.{f.name} must be a finite number, got {value!r}")
        for name in ("Rp_m", "rho0_m", "b", "a1", "a2", "delta_m", "goal_tolerance_m", "stall_progress_m"):
            if getattr(self, name) <= 0:
                raise ApfConfigError(f"ApfConfig.{name} must be > 0, got {getattr(self, name)}")
        if self.mu < 0 or self.loop_floor < 0:
            raise ApfConfigError(f"ApfConfig.mu and loop_floor must be >= 0, got {self.mu}, {self.loop_floor}")
        if self.loop_sense not in (-1, 1):
            raise ApfConfigError(f"ApfConfig.loop_sense must be +1 or -1, got {self.loop_sense}")
        if self.stall_window < 1 or self.max_iterations < 1 or self.escape_window < 1:
            raise ApfConfigError("ApfConfig.stall_window, escape_window and max_iterations must be >= 1")
        if self.goal_tolerance_m < self.delta_m:
            raise ApfConfigError(
                f"ApfConfig.goal_tolerance_m ({self.goal_tolerance_m}) must be >= delta_m ({self.delta_m})"
            )


@dataclass(frozen=True)
class ApfResult:
    """Outcome of one APF run.

    Attributes:
        path_xy_m: (M, 2) polyline from the start; ends exactly at the target when reached (m).
        reached: the target was reached within ``goal_tolerance_m``.
        iterations: number of steps taken.
        exit_reason: why the run stopped.
    """

    path_xy_m: FloatArray
    reached: bool
    iterations: int
    exit_reason: ExitReason


def as_obstacle_array(obstacles_xy_r: object) -> FloatArray:
    """Validate and return obstacles as a float (K, 3) array of (x_m, y_m, radius_m)."""
    obs = np.asarray(obstacles_xy_r, dtype=np.float64)
    if obs.size == 0:
        return np.zeros((0, 3))
    if obs.ndim != 2 or obs.shape[1] != 3:
        raise PlannerError(f"obstacles must be a (K, 3) array of (x_m, y_m, radius_m), got shape {obs.shape}")
    if not np.all(np.isfinite(obs)):
        raise PlannerError("obstacles contain NaN or inf")
    if np.any(obs[:, 2] <= 0):
        raise PlannerError("obstacle radii must be > 0")
    return obs


# --------------------------------------------------------------------------- potentials


def _surface_geometry(xy: FloatArray, obs: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Offsets (..., K, 2), centre distances (..., K) and surface distances (..., K)."""
    diff = xy[..., None, :] - obs[:, :2]
    dist_c = np.sqrt(np.sum(diff * diff, axis=-1))
    return diff, dist_c, dist_c - obs[:, 2]


def repulsive_potential(xy_m: FloatArray, obstacles_xy_r: FloatArray, config: ApfConfig) -> FloatArray:
    """Sum of the barriers ``b[(d/rho0)^2 - 2 ln(d/rho0) - 1]`` at points (..., 2); +inf inside."""
    xy = np.asarray(xy_m, dtype=np.float64)
    obs = as_obstacle_array(obstacles_xy_r)
    _, _, d = _surface_geometry(xy, obs)
    rho = config.rho0_m
    with np.errstate(divide="ignore", invalid="ignore"):
        q = d / rho
        u = config.b * (q * q - 2.0 * np.log(q) - 1.0)
    u = np.where(d > rho, 0.0, np.where(d <= 0, np.inf, u))
    return np.asarray(np.sum(u, axis=-1), dtype=np.float64)


def repulsive_force(xy_m: FloatArray, obstacles_xy_r: FloatArray, config: ApfConfig) -> FloatArray:
    """Sum of ``2 b (1/d - d/rho0^2) n`` at points (..., 2) outside the keep-outs."""
    xy = np.asarray(xy_m, dtype=np.float64)
    obs = as_obstacle_array(obstacles_xy_r)
    diff, dist_c, d = _surface_geometry(xy, obs)
    rho = config.rho0_m
    inside_band = (d < rho) & (d > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        mag = np.where(inside_band, 2.0 * config.b * (1.0 / d - d / (rho * rho)) / dist_c, 0.0)
    return np.asarray(np.sum(mag[..., None] * diff, axis=-2), dtype=np.float64)


def attractive_gain(distance_m: FloatArray, config: ApfConfig) -> FloatArray:
    """``a1`` within ``Rp`` of the target, ``a2`` beyond."""
    return np.where(np.asarray(distance_m) <= config.Rp_m, config.a1, config.a2)


def attractive_potential(xy_m: FloatArray, target_xy_m: FloatArray, config: ApfConfig) -> FloatArray:
    """``a l^2`` at points (..., 2), ``l`` the distance to the target."""
    diff = np.asarray(xy_m, dtype=np.float64) - np.asarray(target_xy_m, dtype=np.float64)
    l2 = np.sum(diff * diff, axis=-1)
    return np.asarray(attractive_gain(np.sqrt(l2), config) * l2, dtype=np.float64)


def attractive_force(xy_m: FloatArray, target_xy_m: FloatArray, config: ApfConfig) -> FloatArray:
    """``-2 a (X - X_t)`` at points (..., 2)."""
    diff = np.asarray(xy_m, dtype=np.float64) - np.asarray(target_xy_m, dtype=np.float64)
    dist_t = np.sqrt(np.sum(diff * diff, axis=-1))
    return np.asarray(-2.0 * attractive_gain(dist_t, config)[..., None] * diff, dtype=np.float64)


def _rot90(v: FloatArray) -> FloatArray:
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def _loop_xy(
    f_po: tuple[float, float], f_pt: tuple[float, float], normal: tuple[float, float], cfg: ApfConfig,
    *, sense: int | None, stalled: bool,
) -> tuple[float, float, int]:
    """Float core of :func:`loop_force`: returns ``(lx, ly, sense)``; ``normal`` the unit wall normal."""
    (ox, oy), (tx, ty), (nx, ny) = f_po, f_pt, normal
    n_pt = math.hypot(tx, ty)
    if n_pt == 0.0:
        return 0.0, 0.0, sense or cfg.loop_sense
    if sense is None:
        c = ox * ty - oy * tx
        sense = cfg.loop_sense if abs(c) <= 1e-9 * math.hypot(ox, oy) * n_pt else (1 if c > 0 else -1)
    fx, fy = ox + tx, oy + ty
    n_p = math.hypot(fx, fy)
    if stalled or n_p <= 1e-9 * n_pt:
        m = sense * cfg.loop_floor * n_pt  # magnitude loop_floor*|F_pt| along the wall tangent
        return -m * ny, m * nx, sense
    m = sense * cfg.mu * abs(fx * tx + fy * ty) / (n_pt * n_p)
    return -m * fy, m * fx, sense


def loop_force(
    f_po: FloatArray,
    f_pt: FloatArray,
    config: ApfConfig,
    *,
    sense: int | None = None,
    stalled: bool = False,
    wall_normal: FloatArray | None = None,
) -> tuple[FloatArray, int]:
    """Loop force for one point, and the turning sense it used (see the module docstring).

    Args:
        f_po: (2,) total repulsive force.
        f_pt: (2,) attractive force.
        config: gains (``mu``, ``loop_sense``, ``loop_floor``).
        sense: the turning sense locked for this obstacle encounter; ``None`` takes it
            from the sign of ``(F_po x F_pt)_z`` (``config.loop_sense`` when that is 0).
        stalled: a stagnation point (no progress): the floor ``loop_floor |F_pt|`` along
            the wall tangent ``sense * rot90(n)`` replaces the projection magnitude.
        wall_normal: (2,) unit normal away from the nearest keep-out; default the
            direction of ``f_po``.
    """
    n = np.asarray(f_po if wall_normal is None else wall_normal, dtype=np.float64)
    nn = math.hypot(n[0], n[1])
    nx, ny = (float(n[0] / nn), float(n[1] / nn)) if nn > 0 else (0.0, 0.0)
    po, pt = (float(f_po[0]), float(f_po[1])), (float(f_pt[0]), float(f_pt[1]))
    lx, ly, s = _loop_xy(po, pt, (nx, ny), config, sense=sense, stalled=stalled)
    return np.array([lx, ly]), s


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


def segments_clear_of_bands(
    starts_xy_m: FloatArray, ends_xy_m: FloatArray, obs: FloatArray, rho0_m: float
) -> BoolArray:
    """(L,) True where segment start -> end stays outside every barrier band (vectorised)."""
    a = np.asarray(starts_xy_m, dtype=np.float64)
    b = np.asarray(ends_xy_m, dtype=np.float64)
    if obs.shape[0] == 0:
        return np.ones(len(a), dtype=bool)
    ab = b - a
    len2 = np.maximum(np.sum(ab * ab, axis=1), 1e-300)
    ac = obs[None, :, :2] - a[:, None, :]
    t = np.clip(np.einsum("lkj,lj->lk", ac, ab) / len2[:, None], 0.0, 1.0)
    closest = a[:, None, :] + t[..., None] * ab[:, None, :]
    d = np.hypot(closest[..., 0] - obs[None, :, 0], closest[..., 1] - obs[None, :, 1]) - obs[None, :, 2]
    return np.asarray(np.all(d >= rho0_m, axis=1), dtype=bool)


def _straight(start: FloatArray, goal: FloatArray, cfg: ApfConfig) -> ApfResult:
    """The fixed-step path of a leg that meets no band: the pure attraction, exactly."""
    dist = math.hypot(goal[0] - start[0], goal[1] - start[1])
    if dist <= cfg.goal_tolerance_m:
        n = 0
    else:
        n = min(math.ceil((dist - cfg.goal_tolerance_m) / cfg.delta_m), math.floor(dist / cfg.delta_m))
    steps = start + np.arange(0, n + 1)[:, None] * (cfg.delta_m / max(dist, 1e-300) * (goal - start))
    if dist - n * cfg.delta_m > 0:
        steps = np.vstack([steps, goal])
    return ApfResult(steps, True, n, ExitReason.REACHED)


def plan_apf_through(
    targets_xy_m: object,
    obstacles_xy_r: object,
    config: ApfConfig | None = None,
    method: ApfMethod = ApfMethod.IMPROVED,
) -> list[ApfResult]:
    """:func:`plan_apf` for each leg of a target sequence (M, 2) -> M - 1 results.

    Legs that stay outside every barrier band are generated directly (one vectorised
    test over legs and obstacles); the others are stepped. Each leg starts at its own
    target, whatever the previous leg reached.
    """
    cfg = config or ApfConfig()
    tg = np.asarray(targets_xy_m, dtype=np.float64)
    if tg.ndim != 2 or tg.shape[1] != 2 or len(tg) < 2 or not np.all(np.isfinite(tg)):
        raise PlannerError(f"targets must be a finite (M >= 2, 2) array, got shape {tg.shape}")
    obs = as_obstacle_array(obstacles_xy_r)
    clear = segments_clear_of_bands(tg[:-1], tg[1:], obs, cfg.rho0_m)
    return [
        _straight(tg[k], tg[k + 1], cfg) if clear[k] else plan_apf(tg[k], tg[k + 1], obs, cfg, method)
        for k in range(len(tg) - 1)
    ]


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
                lock_dist = dist
            lx, ly, sense = _loop_xy(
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

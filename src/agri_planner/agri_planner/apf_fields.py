"""APF value types, potentials and forces (see :mod:`agri_planner.apf` for the reading
of the paper and the stepping). Everything here is vectorised over points and obstacles,
except the float core of the loop force used in the stepping loop."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from enum import Enum

import numpy as np

from agri_common.types import FloatArray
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
        reverse_window: band steps without progress after which the loop sense reverses
            (once per obstacle encounter).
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
    reverse_window: int = 400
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
        if min(self.stall_window, self.max_iterations, self.escape_window, self.reverse_window) < 1:
            raise ApfConfigError(
                "ApfConfig.stall_window, escape_window, reverse_window and max_iterations must be >= 1"
            )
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


def loop_force_xy(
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
    lx, ly, s = loop_force_xy(po, pt, (nx, ny), config, sense=sense, stalled=stalled)
    return np.array([lx, ly]), s

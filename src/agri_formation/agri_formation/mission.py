"""Mission wrap: take-off, transit, (formation part), return, landing, for every drone.

All drones fly every leg on one shared progress profile ``lambda(t)`` (a trapezoid
of the longest drone's leg at the transit speed and acceleration), so each drone's
position is ``(1 - lambda) a_i + lambda b_i`` at the same time samples. The distance
between drones i and j is then ``|(1 - lambda) (a_i - a_j) + lambda (b_i - b_j)|``,
checked exactly at every sample, like the obstacle clearance. A route is a list of
waypoint sets; the transit and the return try the direct route first and, when it
fails a check, a route that first slides the formation along its lateral axis to the
home line (outside the field) and then to the homes.

With ``MissionConfig.desync_tolerance_s`` > 0, each leg flies at the highest speed at which a
drone running that late keeps ``desync_separation_m`` from every other
(:mod:`agri_formation.leg_desync`: legs in trail slow down, legs abreast do not), and the
fastest route that passes the checks is chosen instead of the first. The candidates then also
include echelon routes (:mod:`agri_formation.routes`), whose legs are apart in space, with and
without a lead-in along the first pass (a lead-out along the last for the return).

Phases: TAKEOFF (vertical climb at home), TRANSIT (to the first formation sample),
the formation part (phases from the leader), RETURN (to above home), LANDING.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from agri_common.types import FloatArray, Phase
from agri_formation.config import MissionConfig
from agri_formation.errors import FormationConfigError, FormationError
from agri_formation.kernels import leg_kernel, progress_kernel
from agri_formation.leg_desync import desync_safe_speed_mps
from agri_formation.routes import LEAD_M, MAX_CHECKS, echelon_routes, heading_xy

DESYNC_FLOOR_SPEED_MPS = 1.0  # slowest a transit leg is flown for the desync tolerance (m/s)


@dataclass(frozen=True)
class Segment:
    """Positions (n, M, 3) of every drone over M samples and the samples' phase."""

    positions_m: FloatArray
    phase: Phase


def progress_profile(distance_m: float, speed_mps: float, accel_mps2: float, dt_s: float) -> FloatArray:
    """Trapezoidal progress lambda in (0, 1] at t = dt, 2 dt, ..., T (T a multiple of dt).

    The profile is that of ``distance_m`` at ``speed_mps`` and ``accel_mps2`` with T
    rounded up to a whole number of samples (so the limits still hold).
    """
    if distance_m <= 0.0:
        return np.ones(1)
    if distance_m <= speed_mps**2 / accel_mps2:
        t_acc = float(np.sqrt(distance_m / accel_mps2))
        v_top = accel_mps2 * t_acc
        t_total = 2.0 * t_acc
    else:
        t_acc = speed_mps / accel_mps2
        v_top = speed_mps
        t_total = 2.0 * t_acc + (distance_m - v_top * t_acc) / v_top
    m = max(int(np.ceil(t_total / dt_s - 1e-9)), 1)
    scale = t_total / (m * dt_s)  # <= 1: the profile is slowed to end on a sample
    d_acc = 0.5 * accel_mps2 * t_acc**2
    # t = k dt scale; s = 0.5 a t^2, then d_acc + v_top (t - t_acc), then d - 0.5 a (T - t)^2; s / d in [0, 1]
    return progress_kernel(m, dt_s, scale, t_acc, t_total, 0.5 * accel_mps2, d_acc, v_top, distance_m)


def leg(start_m: FloatArray, end_m: FloatArray, *, speed_mps: float, accel_mps2: float, dt_s: float,
        phase: Phase) -> Segment:
    """Straight synchronised leg of every drone from ``start_m`` to ``end_m`` ((n, 3) each)."""
    dist = float(np.max(np.linalg.norm(end_m - start_m, axis=1)))
    lam = progress_profile(dist, speed_mps, accel_mps2, dt_s)
    pos = np.empty((start_m.shape[0], lam.shape[0], 3))
    leg_kernel(np.ascontiguousarray(start_m, dtype=np.float64), np.ascontiguousarray(end_m, dtype=np.float64), lam,
               pos)  # start + lam (end - start)
    return Segment(pos, phase)


def default_homes(
    n: int, first_xy_m: FloatArray, cfg: MissionConfig, last_xy_m: FloatArray | None = None
) -> FloatArray:
    """(n, 2) homes: the configured ones, or a line at ``home_y_m`` centred on x midway
    between the formation's start and its end (``last_xy_m``; the start when None).

    Midway keeps the transit out plus the return home short when the leader's route
    ends far from where it starts (the paper's fields: start at x = 0, end at x = 150).
    """
    if cfg.homes_xy_m:
        homes = np.asarray(cfg.homes_xy_m, dtype=np.float64)
        if homes.shape != (n, 2):
            raise FormationConfigError(f"homes_xy_m has {homes.shape[0]} homes for {n} drones")
        return homes
    last = first_xy_m if last_xy_m is None else last_xy_m
    cx = 0.5 * (float(np.mean(first_xy_m[:, 0])) + float(np.mean(last[:, 0])))
    xs = cx + (np.arange(n) - (n - 1) / 2.0) * cfg.home_spacing_m
    return np.stack([xs, np.full(n, cfg.home_y_m)], axis=1)


def leg_speed_mps(a_m: FloatArray, b_m: FloatArray, cfg: MissionConfig) -> float:
    """Cruise speed of the transit or return leg from ``a_m`` to ``b_m``: the transit speed, or
    less where ``cfg.desync_tolerance_s`` needs it."""
    if cfg.desync_tolerance_s <= 0.0:
        return cfg.transit_speed_mps
    return desync_safe_speed_mps(a_m, b_m, speed_mps=cfg.transit_speed_mps, accel_mps2=cfg.accel_mps2,
                                 late_s=cfg.desync_tolerance_s, separation_m=cfg.desync_separation_m,
                                 floor_mps=DESYNC_FLOOR_SPEED_MPS)


def _route_segments(points: Sequence[FloatArray], cfg: MissionConfig, dt_s: float, phase: Phase) -> list[Segment]:
    return [
        leg(a, b, speed_mps=leg_speed_mps(a, b, cfg), accel_mps2=cfg.accel_mps2, dt_s=dt_s, phase=phase)
        for a, b in itertools.pairwise(points)
        if float(np.max(np.linalg.norm(b - a, axis=1))) > 0.0
    ]


def _slide_waypoint(at_m: FloatArray, axis_xy: FloatArray, home_y_m: float) -> FloatArray | None:
    """The formation slid rigidly along its lateral axis until every drone is at or beyond home y."""
    if abs(axis_xy[1]) < 1e-6:
        return None
    shifts = (home_y_m - at_m[:, 1]) / axis_xy[1]
    shift = float(shifts[np.argmax(np.abs(shifts))])
    out = at_m.copy()
    out[:, :2] += shift * axis_xy[None, :]
    return out


def _spread_waypoint(at_m: FloatArray, axis_xy: FloatArray, spacing_m: float) -> FloatArray:
    """The drones of ``at_m`` on its line along the axis, spaced at least ``spacing_m``, away from the field.

    Moving between ``at_m`` and this keeps every drone on the line in order, so the
    gaps stay at least the smaller of the two; and from the home line it blends as
    well as the homes' own spacing allows.
    """
    s = (at_m[:, :2] - at_m[-1, :2]) @ axis_xy
    order = np.argsort(s)
    spread = s.copy()
    for k in range(len(order) - 2, -1, -1):  # from the drone nearest the field downwards
        i, j = order[k], order[k + 1]
        spread[i] = min(s[i], spread[j] - spacing_m)
    out = at_m.copy()
    out[:, :2] = at_m[-1, :2][None, :] + spread[:, None] * axis_xy[None, :]
    return out


def _echelon_candidates(a_m: FloatArray, b_m: FloatArray, separation_m: float, heading: FloatArray | None,
                        outbound: bool) -> list[list[list[FloatArray]]]:
    """Per lead option (none, ``LEAD_M``), the echelon routes' waypoint lists, shortest first."""
    out: list[list[list[FloatArray]]] = []
    for lead in (0.0, LEAD_M) if heading is not None else (0.0,):
        shift = np.zeros(3)
        if heading is not None:
            shift[:2] = lead * heading
        if outbound:  # ... -> b - lead h -> b
            end = b_m - shift[None, :]
            tail = [end, b_m] if lead > 0.0 else [b_m]
            out.append([[a_m, r, *tail] for r in echelon_routes(a_m, end, separation_m)])
        else:  # a -> a + lead h -> ...
            start = a_m + shift[None, :]
            head = [a_m, start] if lead > 0.0 else [a_m]
            out.append([[*head, r, b_m] for r in echelon_routes(start, b_m, separation_m)])
    return out


def _route_if_ok(pts: Sequence[FloatArray], cfg: MissionConfig, dt_s: float, phase: Phase,
                 ok: Callable[[FloatArray], str | None]) -> tuple[list[Segment], str | None]:
    segs = _route_segments(pts, cfg, dt_s, phase)
    for s in segs:
        why = ok(s.positions_m)
        if why is not None:
            return segs, why
    return segs, None


def choose_route(
    a_m: FloatArray, b_m: FloatArray, *, axis_a: FloatArray, axis_b: FloatArray, cfg: MissionConfig,
    dt_s: float, phase: Phase, ok: Callable[[FloatArray], str | None], outbound: bool,
    heading: FloatArray | None = None,
) -> list[Segment]:
    """The first route from ``a_m`` to ``b_m`` ((n, 3)) whose samples pass ``ok`` (the fastest
    one when ``cfg.desync_tolerance_s`` > 0, since its legs may then be slowed).

    ``ok(positions (n, M, 3))`` returns None or the reason a route fails. ``heading`` is the
    formation's unit heading (xy) at the formation end of the route (for the lead-in / -out).
    """
    candidates: list[list[FloatArray]] = [[a_m, b_m]]
    end, axis = (b_m, axis_b) if outbound else (a_m, axis_a)
    w = _slide_waypoint(end, axis, cfg.home_y_m)
    if w is not None:
        spread = _spread_waypoint(w, axis, cfg.home_spacing_m)
        for via in ([w], [spread, w]):
            candidates.append([a_m, *via, b_m] if outbound else [a_m, *via[::-1], b_m])
    reasons = []
    passed: list[list[Segment]] = []
    for pts in candidates:
        segs, why = _route_if_ok(pts, cfg, dt_s, phase, ok)
        if why is None:
            if cfg.desync_tolerance_s <= 0.0:
                return segs
            passed.append(segs)
        else:
            reasons.append(why)
    if cfg.desync_tolerance_s > 0.0:
        for routes in _echelon_candidates(a_m, b_m, cfg.desync_separation_m, heading, outbound):
            for pts in routes[:MAX_CHECKS]:  # the first that passes is about the fastest: its legs are abreast
                segs, why = _route_if_ok(pts, cfg, dt_s, phase, ok)
                if why is None:
                    passed.append(segs)
                    break
    if passed:
        return min(passed, key=lambda segs: sum(s.positions_m.shape[1] for s in segs))
    raise FormationError(f"no safe {phase.name.lower()} route: " + "; ".join(reasons))


def wrap_mission(
    formation_m: FloatArray, *, axis_first: FloatArray, axis_last: FloatArray, cfg: MissionConfig,
    dt_s: float, ok: Callable[[FloatArray], str | None],
) -> tuple[list[Segment], list[Segment]]:
    """Segments before (take-off, transit) and after (return, landing) the formation part.

    ``formation_m`` is (n, N, 3): every drone's formation part.
    """
    n = formation_m.shape[0]
    first, last = formation_m[:, 0, :], formation_m[:, -1, :]
    homes = default_homes(n, first[:, :2], cfg, last[:, :2])
    ground = np.column_stack([homes, np.zeros(n)])
    up = np.column_stack([homes, np.full(n, cfg.altitude_m)])
    why = ok(np.stack([ground, up], axis=1))
    if why is not None:
        raise FormationError(f"homes are not safe: {why}")
    climb = leg(ground, up, speed_mps=cfg.climb_speed_mps, accel_mps2=cfg.accel_mps2, dt_s=dt_s, phase=Phase.TAKEOFF)
    land = leg(up, ground, speed_mps=cfg.climb_speed_mps, accel_mps2=cfg.accel_mps2, dt_s=dt_s, phase=Phase.LANDING)
    h_first = heading_xy(formation_m, at_end=False) if cfg.desync_tolerance_s > 0.0 else None
    h_last = heading_xy(formation_m, at_end=True) if cfg.desync_tolerance_s > 0.0 else None
    before = [climb, *choose_route(up, first, axis_a=axis_first, axis_b=axis_first, cfg=cfg, dt_s=dt_s,
                                   phase=Phase.TRANSIT, ok=ok, outbound=True, heading=h_first)]
    after = [*choose_route(last, up, axis_a=axis_last, axis_b=axis_last, cfg=cfg, dt_s=dt_s,
                           phase=Phase.RETURN, ok=ok, outbound=False, heading=h_last), land]
    return before, after

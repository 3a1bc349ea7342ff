"""Boustrophedon coverage route of the formation leader (local ENU, m).

Passes are straight lines at the pass angle (x axis = 0 rad, counter-clockwise),
spaced by the formation swath ``n_drones * 2 * spray_radius_m`` (30 m for the paper)
and centred on the field's extent across the passes. The formation uses world-frame
rigid offsets, so the leader at the centre of the swath carries the whole swath along
the pass. Each pass runs over the whole along-track extent of the swath strip clipped
to the field: the leader's spray is on from where the strip enters the field to where
it leaves it, so the edge drones' spray discs reach the boundary and the corners (a
disc spilling outside the field is outside-spray, not over-spray).

Between passes the leader turns outside the field: a straight run-out of
``runout_m`` beyond the later of the two pass ends, then a half circle of diameter one
swath (the formation translates laterally by one swath). The turns must stay within
``turn_margin_m`` of the field, else :class:`PlannerError`.

Obstacle contract: the route and the path planned along it keep ONLY THE LEADER clear
of every keep-out (R0 + the field's ``keepout_margin_m``). The followers' paths are
deformed around the keep-outs by the formation stage (agri_formation), which owns
their clearance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from shapely.geometry import Polygon

from agri_common.field import Field
from agri_common.types import FloatArray, Phase
from agri_planner import path_kernels
from agri_planner.errors import PlannerConfigError, PlannerError


class LegKind(IntEnum):
    """Kind of a leg between two route targets (values are the trajectory phases)."""

    PASS = Phase.SPRAY
    TURN = Phase.TURN


@dataclass(frozen=True)
class RouteConfig:
    """Coverage-route options.

    Attributes:
        n_drones: drones in the formation (abreast, across the pass).
        spray_radius_m: spray disc radius of one drone (m).
        pass_angle_rad: pass direction (rad, ENU, from +x); ``None`` chooses the angle
            with the fewest passes (fewest turns) among the convex hull's edge directions.
        turn_margin_m: how far outside the field a turn may go (m).
        runout_m: straight beyond the field edge before the turn's half circle (m); 3 m is
            three smoothing deviations of the time law, so the pass is straight up to the edge.
        turn_step_rad: angular spacing of the turn targets on the half circle (rad).
        pass_target_spacing_m: spacing of intermediate targets along a pass (m); 15 m is
            the paper's Rp, so the attraction along a pass stays in its a1 regime and the
            path returns to the pass line within one spacing after an obstacle.
    """

    n_drones: int = 5
    spray_radius_m: float = 3.0
    pass_angle_rad: float | None = None
    turn_margin_m: float = 20.0
    runout_m: float = 3.0
    turn_step_rad: float = math.radians(5.0)
    pass_target_spacing_m: float = 15.0

    def __post_init__(self) -> None:
        if isinstance(self.n_drones, bool) or not isinstance(self.n_drones, int) or self.n_drones < 1:
            raise PlannerConfigError(f"n_drones must be an integer >= 1, got {self.n_drones!r}")
        for name in ("spray_radius_m", "turn_margin_m", "runout_m", "turn_step_rad", "pass_target_spacing_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise PlannerConfigError(f"{name} must be finite and > 0, got {v!r}")
        if self.pass_angle_rad is not None and not math.isfinite(self.pass_angle_rad):
            raise PlannerConfigError(f"pass_angle_rad must be finite, got {self.pass_angle_rad!r}")
        if self.turn_step_rad > math.pi / 4:
            raise PlannerConfigError(f"turn_step_rad must be <= pi/4, got {self.turn_step_rad}")

    @property
    def swath_m(self) -> float:
        """Formation swath width: n_drones spray diameters (m)."""
        return self.n_drones * 2.0 * self.spray_radius_m


@dataclass(frozen=True)
class Route:
    """Ordered targets of the leader and the kind of each leg between them.

    Attributes:
        targets_xy_m: (M, 2) targets; the first is the start of the first pass (m).
        leg_kinds: (M - 1,) :class:`LegKind` of the leg from target i to i + 1.
        pass_angle_rad: the pass direction used (rad).
        swath_m: pass spacing (m).
        n_passes: number of passes.
    """

    targets_xy_m: FloatArray
    leg_kinds: tuple[LegKind, ...]
    pass_angle_rad: float
    swath_m: float
    n_passes: int


WIDTH_SLACK_M = 0.05
"""A field wider than a whole number of swaths by less than this needs no extra pass
(a GeoJSON field converted to metres is 90.00004 m wide, not 90)."""


def _n_passes(width_m: float, swath_m: float) -> int:
    return max(1, math.ceil((width_m - WIDTH_SLACK_M) / swath_m))


@dataclass(frozen=True)
class _PassFrame:
    """The field's rings in the pass frame (along-track s, across-track c) (m).

    Attributes:
        a_s, a_c, b_s, b_c: (E,) start and end of every ring edge (every vertex starts one).
        bounds: (s_min, c_min, s_max, c_max).
    """

    a_s: FloatArray
    a_c: FloatArray
    b_s: FloatArray
    b_c: FloatArray
    bounds: tuple[float, float, float, float]


def _pass_frame(poly: Polygon, angle_rad: float) -> _PassFrame:
    """Rotate ``poly`` by ``-angle_rad`` about the origin (the arithmetic of shapely's
    ``affinity.rotate``, on the coordinate arrays)."""
    cosp, sinp = math.cos(-angle_rad), math.sin(-angle_rad)
    cosp = 0.0 if abs(cosp) < 2.5e-16 else cosp
    sinp = 0.0 if abs(sinp) < 2.5e-16 else sinp
    rings = [np.asarray(poly.exterior.coords)] + [np.asarray(r.coords) for r in poly.interiors]
    xy = np.concatenate(rings)[:, :2]
    s = cosp * xy[:, 0] + -sinp * xy[:, 1]
    c = sinp * xy[:, 0] + cosp * xy[:, 1]
    ends = np.cumsum([len(r) for r in rings])
    last = np.zeros(len(xy), dtype=bool)
    last[ends - 1] = True  # the closing vertex of each ring starts no edge
    start, nxt = ~last, np.roll(~last, 1)
    bounds = (float(s.min()), float(c.min()), float(s.max()), float(c.max()))
    return _PassFrame(s[start], c[start], s[nxt], c[nxt], bounds)


def count_passes(field: Field, angle_rad: float, swath_m: float) -> int:
    """Number of passes at ``angle_rad``: ceil(across-track extent / swath)."""
    _, c0, _, c1 = _pass_frame(field.boundary, angle_rad).bounds
    return _n_passes(c1 - c0, swath_m)


def pass_strips(boundary: Polygon, angle_rad: float, swath_m: float) -> list[tuple[float, float, float]]:
    """(across c, s_min, s_max) of each pass's swath strip clipped to ``boundary``, in the
    pass frame rotated by ``-angle_rad`` (m); strips that meet it in zero area are left out."""
    return _strip_extents(_pass_frame(boundary, angle_rad), swath_m)


def _best_angle(field: Field, swath_m: float) -> tuple[float, list[tuple[float, float, float]]]:
    """:func:`auto_pass_angle` and the strips of its passes."""
    hull = np.asarray(field.boundary.convex_hull.exterior.coords)
    edges = np.diff(hull, axis=0)
    angles = sorted({round(math.atan2(e[1], e[0]) % math.pi, 12) for e in edges if np.hypot(e[0], e[1]) > 0})
    best: tuple[int, float, float] | None = None
    best_strips: list[tuple[float, float, float]] = []
    for a in angles:
        frame = _pass_frame(field.boundary, a)
        strips = _strip_extents(frame, swath_m)
        key = (_n_passes(frame.bounds[3] - frame.bounds[1], swath_m), sum(b - s for _, s, b in strips), a)
        if best is None or key < best:
            best, best_strips = key, strips
    if best is None:
        return 0.0, _strip_extents(_pass_frame(field.boundary, 0.0), swath_m)
    return best[2], best_strips


def auto_pass_angle(field: Field, swath_m: float) -> float:
    """Pass angle with the fewest passes among the convex hull's edge directions.

    Ties go to the angle with the shortest total pass length, then to the smallest angle
    in [0, pi).
    """
    return _best_angle(field, swath_m)[0]


def _pass_offsets(c0: float, c1: float, swath_m: float) -> FloatArray:
    n = _n_passes(c1 - c0, swath_m)
    first = c0 + 0.5 * ((c1 - c0) - n * swath_m) + 0.5 * swath_m
    return np.array([first + k * swath_m for k in range(n)])


def _strip_extents(frame: _PassFrame, swath_m: float) -> list[tuple[float, float, float]]:
    """(across c, s_min, s_max) of each pass's swath strip clipped to the field.

    The along-track extent of the field within the strip ``|c - c_k| <= swath / 2`` is
    reached at a vertex inside the strip or where an edge crosses one of its two lines,
    so it is computed from those points for every pass at once. A strip that meets the
    field in zero area (only along a line or at a point) gives no pass.
    """
    _, c_min, _, c_max = frame.bounds
    c = _pass_offsets(c_min, c_max, swath_m)
    lo, hi = c - 0.5 * swath_m, c + 0.5 * swath_m
    has_area = (lo < c_max) & (hi > c_min)
    c, lo, hi = c[has_area], lo[has_area], hi[has_area]
    vs, vc = frame.a_s[None, :], frame.a_c[None, :]
    in_strip = (vc >= lo[:, None]) & (vc <= hi[:, None])
    s_min = np.where(in_strip, vs, np.inf).min(axis=1, initial=np.inf)
    s_max = np.where(in_strip, vs, -np.inf).max(axis=1, initial=-np.inf)
    ds = (frame.b_s - frame.a_s)[None, :]
    for line in (lo, hi):
        da = frame.a_c[None, :] - line[:, None]
        db = frame.b_c[None, :] - line[:, None]
        crosses = da * db < 0
        with np.errstate(divide="ignore", invalid="ignore"):
            s_x = vs + da / (da - db) * ds
        s_min = np.minimum(s_min, np.where(crosses, s_x, np.inf).min(axis=1, initial=np.inf))
        s_max = np.maximum(s_max, np.where(crosses, s_x, -np.inf).max(axis=1, initial=-np.inf))
    return [(float(ck), float(a), float(b)) for ck, a, b in zip(c, s_min, s_max, strict=True)]


def build_route(field: Field, config: RouteConfig) -> Route:
    """The leader's boustrophedon route over ``field``.

    Raises:
        PlannerError: the turns do not fit within ``turn_margin_m`` of the field.
    """
    w = config.swath_m
    if config.pass_angle_rad is None:
        angle, strips = _best_angle(field, w)
    else:
        angle = config.pass_angle_rad
        strips = _strip_extents(_pass_frame(field.boundary, angle), w)
    if not strips:
        raise PlannerError(f"{field.source}: no pass of the route intersects the field")
    pts: list[tuple[float, float]] = []
    kinds: list[LegKind] = []
    forward = True
    for k, (c, a, b) in enumerate(strips):
        start, end = (a, b) if forward else (b, a)
        if k == 0:
            pts.append((start, c))
        else:
            kinds.append(LegKind.TURN)  # from the turn's last target to this pass's start
            pts.append((start, c))
        n_legs = max(1, math.ceil(abs(end - start) / config.pass_target_spacing_m - 1e-9))
        for s_k in np.linspace(start, end, n_legs + 1)[1:]:
            kinds.append(LegKind.PASS)
            pts.append((float(s_k), c))
        if k + 1 < len(strips):
            c_next, a_next, b_next = strips[k + 1]
            sign = 1.0 if forward else -1.0
            s_turn = (max(b, b_next) if forward else min(a, a_next)) + sign * config.runout_m
            radius = 0.5 * (c_next - c)
            n_arc = max(2, math.ceil(math.pi / config.turn_step_rad))
            kinds.append(LegKind.TURN)
            pts.append((s_turn, c))
            for th in np.linspace(0.0, math.pi, n_arc + 1)[1:]:
                kinds.append(LegKind.TURN)
                pts.append((s_turn + sign * radius * math.sin(th), c + radius * (1.0 - math.cos(th))))
        forward = not forward
    local = np.asarray(pts, dtype=np.float64)
    ca, sa = math.cos(angle), math.sin(angle)
    world = np.column_stack([ca * local[:, 0] - sa * local[:, 1], sa * local[:, 0] + ca * local[:, 1]])
    keep = np.ones(len(world), dtype=bool)
    keep[1:] = np.hypot(*np.diff(world, axis=0).T) > 1e-9
    world = world[keep]
    kinds_arr = [kd for kd, kp in zip(kinds, keep[1:], strict=True) if kp]
    route = Route(world, tuple(kinds_arr), float(angle), w, len(strips))
    excursion = route_excursion_m(field, route.targets_xy_m)
    if excursion > config.turn_margin_m + 1e-6:
        raise PlannerError(
            f"{field.source}: the turns go {excursion:.1f} m outside the field but turn_margin_m is "
            f"{config.turn_margin_m:.1f} m (a turn needs runout_m + swath/2 = {config.runout_m + w / 2:.1f} m)"
        )
    return route


def route_excursion_m(field: Field, xy_m: FloatArray) -> float:
    """Largest distance of the points (N, 2) outside the field boundary (0 when all inside)."""
    d = excursions_m(field, xy_m)
    return float(np.max(d)) if len(d) else 0.0


def excursions_m(field: Field, xy_m: FloatArray) -> FloatArray:
    """Distance (m) of each point (N, 2) outside the field boundary, 0 inside or on it.

    On a convex field without holes one compiled pass (half-plane tests, then the nearest
    edge for the points outside, :func:`agri_planner.path_kernels.convex_excursion`);
    otherwise shapely's point-polygon distance for the points shapely finds outside.
    """
    pts = np.ascontiguousarray(xy_m, dtype=np.float64).reshape(-1, 2)
    ring = convex_ring(field.boundary)
    if ring is not None:
        return path_kernels.convex_excursion(ring, pts)
    import shapely

    out = np.zeros(len(pts))
    outside = ~shapely.contains_xy(field.boundary, pts[:, 0], pts[:, 1])
    if outside.any():
        out[outside] = shapely.distance(field.boundary, shapely.points(pts[outside]))
    return out


def convex_ring(poly: Polygon) -> FloatArray | None:
    """The exterior of ``poly`` closed, counter-clockwise and without repeated vertices
    (E + 1, 2) when ``poly`` is convex without holes, else None."""
    if len(poly.interiors):
        return None
    ring = np.asarray(poly.exterior.coords)[:, :2]
    e = np.diff(ring, axis=0)
    keep = np.any(e != 0, axis=1)
    starts = ring[:-1][keep]
    e = e[keep]
    turn = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    if np.all(turn <= 0):
        starts = starts[::-1]  # clockwise: reverse
    elif not np.all(turn >= 0):
        return None
    return np.ascontiguousarray(np.vstack([starts, starts[:1]]))


def path_within(field: Field, xy_m: FloatArray, margin_m: float) -> bool:
    """All points (N, 2) lie within ``margin_m`` (+ 1 um) of the field: their distance
    outside the boundary (:func:`excursions_m`) is at most that."""
    return bool(np.all(excursions_m(field, xy_m) <= margin_m + 1e-6))

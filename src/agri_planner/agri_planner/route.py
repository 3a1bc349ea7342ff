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
from shapely import affinity
from shapely.geometry import Polygon, box

from agri_common.field import Field
from agri_common.types import FloatArray, Phase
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


def _rotated(poly: Polygon, angle_rad: float) -> Polygon:
    """The polygon in the pass frame (along-track s = x', across c = y')."""
    return affinity.rotate(poly, -angle_rad, origin=(0.0, 0.0), use_radians=True)


def count_passes(field: Field, angle_rad: float, swath_m: float) -> int:
    """Number of passes at ``angle_rad``: ceil(across-track extent / swath)."""
    _, c0, _, c1 = _rotated(field.boundary, angle_rad).bounds
    return _n_passes(float(c1) - float(c0), swath_m)


def auto_pass_angle(field: Field, swath_m: float) -> float:
    """Pass angle with the fewest passes among the convex hull's edge directions.

    Ties go to the angle with the shortest total pass length, then to the smallest angle
    in [0, pi).
    """
    hull = np.asarray(field.boundary.convex_hull.exterior.coords)
    edges = np.diff(hull, axis=0)
    angles = sorted({round(math.atan2(e[1], e[0]) % math.pi, 12) for e in edges if np.hypot(e[0], e[1]) > 0})
    best: tuple[int, float, float] | None = None
    for a in angles:
        key = (count_passes(field, a, swath_m), _total_pass_length(field, a, swath_m), a)
        if best is None or key < best:
            best = key
    return 0.0 if best is None else best[2]


def _pass_offsets(rot: Polygon, swath_m: float) -> list[float]:
    _, c0, _, c1 = rot.bounds
    n = _n_passes(c1 - c0, swath_m)
    first = c0 + 0.5 * ((c1 - c0) - n * swath_m) + 0.5 * swath_m
    return [first + k * swath_m for k in range(n)]


def _strip_extents(rot: Polygon, swath_m: float) -> list[tuple[float, float, float]]:
    """(across c, s_min, s_max) of each pass's swath strip clipped to the field."""
    s0, _, s1, _ = rot.bounds
    out = []
    for c in _pass_offsets(rot, swath_m):
        strip = box(s0 - 1.0, c - 0.5 * swath_m, s1 + 1.0, c + 0.5 * swath_m).intersection(rot)
        if strip.is_empty or strip.area <= 0:
            continue
        a, _, b, _ = strip.bounds
        out.append((c, float(a), float(b)))
    return out


def _total_pass_length(field: Field, angle_rad: float, swath_m: float) -> float:
    return sum(b - a for _, a, b in _strip_extents(_rotated(field.boundary, angle_rad), swath_m))


def build_route(field: Field, config: RouteConfig) -> Route:
    """The leader's boustrophedon route over ``field``.

    Raises:
        PlannerError: the turns do not fit within ``turn_margin_m`` of the field.
    """
    w = config.swath_m
    angle = config.pass_angle_rad if config.pass_angle_rad is not None else auto_pass_angle(field, w)
    rot = _rotated(field.boundary, angle)
    strips = _strip_extents(rot, w)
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
    import shapely

    pts = shapely.points(np.asarray(xy_m, dtype=np.float64))
    d = shapely.distance(field.boundary, pts)
    return float(np.max(d)) if len(d) else 0.0


def path_within(field: Field, xy_m: FloatArray, margin_m: float) -> bool:
    """All points (N, 2) lie within ``margin_m`` of the field (vectorised point test)."""
    import shapely

    pts = np.asarray(xy_m, dtype=np.float64)
    region = field.boundary.buffer(margin_m + 1e-6)
    return bool(np.all(shapely.contains_xy(region, pts[:, 0], pts[:, 1])))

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
from agri_common.types import FloatArray, IntArray, Phase
from agri_planner import path_kernels, route_kernels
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


_LEG_KINDS = {int(k): k for k in LegKind}


def _ring_vertices(poly: Polygon) -> tuple[FloatArray, IntArray]:
    """The vertices (V, 2) of every closed ring of ``poly`` and the first vertex of each
    edge (every vertex but the closing one of each ring starts an edge)."""
    rings = [np.asarray(poly.exterior.coords)] + [np.asarray(r.coords) for r in poly.interiors]
    xy = np.ascontiguousarray(np.concatenate(rings)[:, :2], dtype=np.float64)
    ends = np.cumsum([len(r) for r in rings])
    starts = np.ones(len(xy), dtype=bool)
    starts[ends - 1] = False
    return xy, np.flatnonzero(starts).astype(np.int64)


def _strips(poly: Polygon, angle_rad: float, swath_m: float) -> tuple[FloatArray, int]:
    """(P, 3) strips ``(c, s_min, s_max)`` at ``angle_rad`` and the pass count (:func:`pass_strips`)."""
    xy, edge_start = _ring_vertices(poly)
    return route_kernels.strips_kernel(xy, edge_start, float(angle_rad), float(swath_m), WIDTH_SLACK_M)


def count_passes(field: Field, angle_rad: float, swath_m: float) -> int:
    """Number of passes at ``angle_rad``: ceil(across-track extent / swath)."""
    return int(_strips(field.boundary, angle_rad, swath_m)[1])


def pass_strips(boundary: Polygon, angle_rad: float, swath_m: float) -> list[tuple[float, float, float]]:
    """(across c, s_min, s_max) of each pass's swath strip clipped to ``boundary``, in the
    pass frame rotated by ``-angle_rad`` (m); strips that meet it in zero area are left out.

    The passes are centred on the field's across-track extent, ``swath_m`` apart. The
    along-track extent of the field within the strip ``|c - c_k| <= swath / 2`` is reached
    at a vertex inside the strip or where an edge crosses one of its two lines, so it is
    computed from those points (:func:`agri_planner.route_kernels.strips_kernel`).
    """
    return [(float(c), float(a), float(b)) for c, a, b in _strips(boundary, angle_rad, swath_m)[0]]


def _best_angle(field: Field, swath_m: float) -> tuple[float, FloatArray]:
    """:func:`auto_pass_angle` and the strips of its passes."""
    hull = np.asarray(field.boundary.convex_hull.exterior.coords)
    edges = np.diff(hull, axis=0)
    angles = sorted({round(math.atan2(e[1], e[0]) % math.pi, 12) for e in edges.tolist() if math.hypot(*e) > 0})
    xy, edge_start = _ring_vertices(field.boundary)
    best: tuple[int, float, float] | None = None
    best_strips = np.zeros((0, 3))
    for a in angles:
        strips, n = route_kernels.strips_kernel(xy, edge_start, a, swath_m, WIDTH_SLACK_M)
        key = (int(n), sum(b - s for _, s, b in strips.tolist()), a)
        if best is None or key < best:
            best, best_strips = key, strips
    if best is None:
        return 0.0, route_kernels.strips_kernel(xy, edge_start, 0.0, swath_m, WIDTH_SLACK_M)[0]
    return best[2], best_strips


def auto_pass_angle(field: Field, swath_m: float) -> float:
    """Pass angle with the fewest passes among the convex hull's edge directions.

    Ties go to the angle with the shortest total pass length, then to the smallest angle
    in [0, pi).
    """
    return _best_angle(field, swath_m)[0]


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
        strips = _strips(field.boundary, angle, w)[0]
    if len(strips) == 0:
        raise PlannerError(f"{field.source}: no pass of the route intersects the field")
    n_arc = max(2, math.ceil(math.pi / config.turn_step_rad))
    world, kinds = route_kernels.route_points_kernel(
        strips, config.pass_target_spacing_m, config.runout_m, n_arc, float(angle),
        int(LegKind.PASS), int(LegKind.TURN),
    )
    route = Route(world, tuple([_LEG_KINDS[k] for k in kinds.tolist()]), float(angle), w, len(strips))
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
    ring = np.ascontiguousarray(np.asarray(poly.exterior.coords)[:, :2], dtype=np.float64)
    convex, ccw = route_kernels.convex_ccw_ring(ring)
    return ccw if convex else None


def path_within(field: Field, xy_m: FloatArray, margin_m: float) -> bool:
    """All points (N, 2) lie within ``margin_m`` (+ 1 um) of the field: their distance
    outside the boundary (:func:`excursions_m`) is at most that."""
    return bool(np.all(excursions_m(field, xy_m) <= margin_m + 1e-6))

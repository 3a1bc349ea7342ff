"""The compiled route (route_kernels) against the plain Python formulation it replaced."""

from __future__ import annotations

import math

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon, box

from agri_common.field import Field
from agri_planner.route import LegKind, RouteConfig, build_route, convex_ring, pass_strips


def _plain_route(field: Field, cfg: RouteConfig, angle: float) -> tuple[np.ndarray, list[LegKind]]:
    """Targets and leg kinds of the boustrophedon, built point by point in Python."""
    strips = pass_strips(field.boundary, angle, cfg.swath_m)
    pts: list[tuple[float, float]] = []
    kinds: list[LegKind] = []
    forward = True
    for k, (c, a, b) in enumerate(strips):
        start, end = (a, b) if forward else (b, a)
        if k > 0:
            kinds.append(LegKind.TURN)
        pts.append((start, c))
        n_legs = max(1, math.ceil(abs(end - start) / cfg.pass_target_spacing_m - 1e-9))
        for s_k in np.linspace(start, end, n_legs + 1)[1:]:
            kinds.append(LegKind.PASS)
            pts.append((float(s_k), c))
        if k + 1 < len(strips):
            c_next, a_next, b_next = strips[k + 1]
            sign = 1.0 if forward else -1.0
            s_turn = (max(b, b_next) if forward else min(a, a_next)) + sign * cfg.runout_m
            radius = 0.5 * (c_next - c)
            kinds.append(LegKind.TURN)
            pts.append((s_turn, c))
            for th in np.linspace(0.0, math.pi, max(2, math.ceil(math.pi / cfg.turn_step_rad)) + 1)[1:]:
                kinds.append(LegKind.TURN)
                pts.append((s_turn + sign * radius * math.sin(th), c + radius * (1.0 - math.cos(th))))
        forward = not forward
    local = np.asarray(pts)
    ca, sa = math.cos(angle), math.sin(angle)
    world = np.column_stack([ca * local[:, 0] - sa * local[:, 1], sa * local[:, 0] + ca * local[:, 1]])
    keep = np.ones(len(world), dtype=bool)
    keep[1:] = np.hypot(*np.diff(world, axis=0).T) > 1e-9
    return world[keep], [kd for kd, kp in zip(kinds, keep[1:], strict=True) if kp]


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(20.0, 90.0), min_size=3, max_size=10), st.floats(0.0, math.pi),
       st.floats(5.0, 40.0), st.floats(4.0, 20.0), st.sampled_from([math.radians(5), math.radians(30)]))
def test_route_is_the_plain_boustrophedon(
    radii: list[float], angle: float, swath_half: float, spacing: float, turn_step: float
) -> None:
    th = np.linspace(0.0, 2 * math.pi, len(radii), endpoint=False)
    fld = Field(Polygon(np.column_stack([radii * np.cos(th), radii * np.sin(th)])), source="t.yaml")
    cfg = RouteConfig(n_drones=1, spray_radius_m=swath_half, pass_angle_rad=angle, turn_margin_m=500.0,
                      pass_target_spacing_m=spacing, turn_step_rad=turn_step)
    route = build_route(fld, cfg)
    want, kinds = _plain_route(fld, cfg, angle)
    np.testing.assert_array_equal(route.targets_xy_m, want)
    assert list(route.leg_kinds) == kinds


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(10.0, 80.0), min_size=3, max_size=12), st.booleans())
def test_convex_ring_is_the_oriented_hull(radii: list[float], clockwise: bool) -> None:
    th = np.linspace(0.0, 2 * math.pi, len(radii), endpoint=False)
    poly = shapely.geometry.polygon.orient(Polygon(np.column_stack([radii * np.cos(th), radii * np.sin(th)])),
                                           -1.0 if clockwise else 1.0)
    ring = convex_ring(poly)
    hull = poly.convex_hull
    if ring is None:
        assert poly.area < hull.area * (1 - 1e-12)  # a dent: not convex
        return
    assert Polygon(ring).exterior.is_ccw
    assert Polygon(ring).symmetric_difference(poly).area < 1e-9 * poly.area
    assert np.array_equal(ring[0], ring[-1])


def test_convex_ring_refuses_holes() -> None:
    assert convex_ring(box(0, 0, 10, 10).difference(box(4, 4, 6, 6))) is None

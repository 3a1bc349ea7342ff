"""The element-wise checks against shapely and Field.clearance_m."""

from __future__ import annotations

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon

from agri_common.field import field_from_dict
from agri_formation.checks import TOLERANCE_M, contains_xy, keepout_clearance_m, pairwise_min_distance_m


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans())
def test_contains_xy_is_shapelys_up_to_the_tolerance(seed: int, convex: bool) -> None:
    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, 7))
    radii = rng.uniform(10.0, 30.0, 7) if not convex else np.full(7, 20.0)
    poly = Polygon(np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1))
    if not poly.is_valid:
        return
    pts = rng.uniform(-35.0, 35.0, (2000, 2))
    got = contains_xy(poly, pts[:, 0], pts[:, 1])
    want = shapely.contains_xy(poly, pts[:, 0], pts[:, 1])
    near_edge = shapely.distance(poly.boundary, shapely.points(pts)) <= 2 * TOLERANCE_M
    np.testing.assert_array_equal(got[~near_edge], want[~near_edge])


def test_keepout_clearance_and_separation_match_the_plain_forms() -> None:
    rng = np.random.default_rng(3)
    fld = field_from_dict({"name": "f", "boundary": [[0, 0], [50, 0], [50, 40], [0, 40]], "keepout_margin_m": 1.0,
                           "obstacles": [{"name": "a", "center": [10, 10], "radius_m": 2.0},
                                         {"name": "b", "center": [30, 25], "radius_m": 4.0}]})
    pos = rng.uniform(0.0, 50.0, (4, 500, 3))
    np.testing.assert_allclose(keepout_clearance_m(fld, pos), fld.clearance_m(pos[..., :2]), atol=1e-12)
    plain = np.min([np.linalg.norm(pos[i] - pos[j], axis=1) for i in range(4) for j in range(i + 1, 4)], axis=0)
    np.testing.assert_allclose(pairwise_min_distance_m(pos), plain, atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 6))
def test_kernel_minima_equal_the_element_wise_minima(seed: int, n: int) -> None:
    from agri_formation.checks import checked_margins, min_clearance_m, min_separation_m

    rng = np.random.default_rng(seed)
    fld = field_from_dict({"name": "f", "boundary": [[0, 0], [50, 0], [50, 40], [0, 40]], "keepout_margin_m": 0.5,
                           "obstacles": [{"name": f"o{k}", "center": rng.uniform(6, 34, 2).tolist(),
                                          "radius_m": float(rng.uniform(0.5, 5))} for k in range(3)]})
    pos = rng.uniform(-5.0, 55.0, (n, 300, 3))
    want_clr = float(np.min(keepout_clearance_m(fld, pos)))
    want_sep = float(np.min(pairwise_min_distance_m(pos))) if n > 1 else float("inf")
    assert min_clearance_m(fld, pos) == want_clr  # bit for bit: sqrt and - r are monotone
    assert min_separation_m(pos) == want_sep
    _, clr, sep = checked_margins(fld, pos, 0.0, clearance_min_m=-np.inf)
    assert (clr, sep) == (want_clr, want_sep)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans(), st.sampled_from([0.0, 1e-7, 0.5, 1.25, 20.0]))
def test_spraying_check_on_the_valve_off_samples_finds_the_same_excess(seed: int, convex: bool,
                                                                       margin_m: float) -> None:
    """The fan-out's spraying containment check visits only the samples whose base valve is off
    (:func:`max_field_excess_where_m`): a sample with the valve on is over the field, so within
    TOLERANCE_M of the field plus any margin >= 0, and the check decides as on every sample."""
    from agri_formation.checks import field_region, max_field_excess_m, max_field_excess_where_m
    from agri_formation.section import base_spray

    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, 7))
    radii = rng.uniform(15.0, 30.0, 7) if not convex else np.full(7, 20.0)
    ring = np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)
    if not Polygon(ring).is_valid:
        return
    fld = field_from_dict({"name": "f", "boundary": ring.tolist(), "keepout_margin_m": 0.5})
    region = field_region(fld, margin_m)
    pos = rng.uniform(-40.0, 40.0, (3, 400, 3))
    phase = rng.random(400) < 0.7
    on = base_spray(fld, pos[..., :2], phase[None, :])
    full = max_field_excess_m(region, pos, phase)
    where = max_field_excess_where_m(region, pos, phase[None, :] & ~on)
    assert (full > TOLERANCE_M) == (where > TOLERANCE_M)
    if full > TOLERANCE_M:
        assert where == full
    mask = rng.random((3, 400)) < 0.5
    assert max_field_excess_where_m(region, pos, mask) == max_field_excess_m(region, pos[mask][None])


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 1.0), st.integers(1, 4))
def test_inside_convex_kernel_is_the_edge_by_edge_test(seed: int, density: float, n: int) -> None:
    """The containment kernel decides each selected sample as the plain half-plane test of every
    edge (:func:`contains_xy`), whether a drone's samples are mostly selected (tested edge by
    edge over all of them) or not (one by one)."""
    from agri_formation.check_kernels import inside_convex_kernel
    from agri_formation.checks import convex_ring

    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(0.0, 2.0 * np.pi, 6))
    ring = np.stack([20.0 * np.cos(angles), 20.0 * np.sin(angles)], axis=1)
    region = Polygon(ring)
    convex = convex_ring(region)
    if convex is None:
        return
    pos = rng.uniform(-25.0, 25.0, (n, 300, 3))
    pos[:, :40, :2] = ring[rng.integers(6, size=(n, 40))]  # on the corners: on the edges' lines exactly
    sel = rng.random((n, 300)) < rng.uniform(0.0, 1.0, (n, 1)) * density * 2.0
    out = np.empty((n, 300), dtype=np.bool_)
    outside = inside_convex_kernel(pos, sel, convex[0], convex[1], out)
    want = contains_xy(region, pos[..., 0], pos[..., 1]) & sel
    assert np.array_equal(out, want)
    assert outside == int(np.sum(sel & ~want))

"""Section control's stretch search against a brute-force count, and its effect on one pole."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_common.coverage import SprayTrack, coverage_counts, coverage_stats, make_grid
from agri_common.field import field_from_dict
from agri_formation import section
from agri_formation.lateral import _bump_max, _bump_max_every, bump_half_width, envelope, runs
from agri_formation.raster_kernels import pass_counts
from agri_formation.section import best_gap, section_control


def _cost(other: np.ndarray, pre: np.ndarray, post: np.ndarray, first: np.ndarray, last: np.ndarray, *,
          a: int, b: int) -> int:
    """Mis-sprayed cells of the off stretch [a, b), counted pass by pass."""
    if a == b:
        mine = pre | post | (first <= last)
        count = other + mine
    else:
        p1 = pre | (first < a)
        p2 = post | (last >= b)
        count = other + p1 + p2
    return int(np.count_nonzero(count != 1))


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 9), st.integers(0, 2**32 - 1), st.integers(1, 3))
def test_best_gap_is_the_brute_force_optimum(m: int, seed: int, min_gap: int) -> None:
    rng = np.random.default_rng(seed)
    n = 60
    first = rng.integers(0, m + 1, n)  # m: no probe covers the cell
    length = rng.integers(0, m, n)
    last = np.where(first < m, np.minimum(first + length, m - 1), -1)
    other = rng.integers(0, 3, n)
    pre = rng.random(n) < 0.2
    post = rng.random(n) < 0.2
    a, b = best_gap(other, pre, post, first, last, m=m, min_gap=min_gap, min_piece_start=0, min_piece_end=0)
    assert a == b or b - a >= min_gap
    options = [(0, 0)] + [(x, y) for x in range(m + 1) for y in range(x + min_gap, m + 1)]
    best = min(_cost(other, pre, post, first, last, a=x, b=y) for x, y in options)
    assert _cost(other, pre, post, first, last, a=a, b=b) == best


def test_an_off_stretch_over_a_pole_beats_spraying_all_along() -> None:
    # Lane y = 39 meets a pole at (22, 40) (keep-out 2.5 m + 0.25 m buffer); lanes 33 and 45 are clear.
    fld = field_from_dict({"name": "pole", "keepout_margin_m": 1.0, "boundary": [[0, 30], [44, 30], [44, 48], [0, 48]],
                           "obstacles": [{"name": "p", "center": [22, 40], "radius_m": 1.5}]})
    x = np.arange(-6.0, 50.0, 0.05)
    r = 2.75
    dip = np.abs(x - 22.0) < r
    y = np.full_like(x, 39.0)
    y[dip] = np.minimum(39.0, 40.0 - np.sqrt(r * r - (x[dip] - 22.0) ** 2))
    lanes = [np.full_like(x, 33.0), y, np.full_like(x, 45.0)]
    xy = np.stack([np.stack([x, lane], 1) for lane in lanes])
    spray = np.ones(xy.shape[:2], dtype=np.bool_)
    detour = np.zeros_like(spray)
    detour[1] = y < 39.0 - 1e-3
    flags = section_control(fld, xy, spray, detour, radius_m=3.0, min_new_fraction=0.9)
    assert not np.all(flags[1][detour[1]])  # part of the detour is off
    np.testing.assert_array_equal(flags[[0, 2]], spray[[0, 2]])  # clear lanes are untouched
    grid = make_grid(fld, pad_m=4.0)

    def missed(f: np.ndarray) -> float:
        s = coverage_stats(grid, coverage_counts(grid, [SprayTrack(i, xy[i], f[i]) for i in range(3)]))
        return s.over_spray_m2 + s.under_spray_m2

    assert missed(flags) < 0.6 * missed(spray)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_stamped_passes_match_the_coverage_modules_capsules(seed: int) -> None:
    rng = np.random.default_rng(seed)
    fld = field_from_dict({"name": "box", "boundary": [[0, 0], [40, 0], [40, 30], [0, 30]]})
    grid = make_grid(fld, 0.2, pad_m=4.0)
    t = np.linspace(0.0, 1.0, 400)
    pts = rng.uniform([5, 5], [35, 25], size=(4, 2))
    xy = np.stack([np.interp(t, np.linspace(0, 1, 4), pts[:, k]) for k in range(2)], axis=1)
    on = np.ones(t.size, dtype=np.bool_)
    on[rng.integers(50, 350):][:rng.integers(0, 80)] = False  # maybe a gap: two passes
    stamped = pass_counts(grid, xy, on, 3.0).reshape(grid.shape)
    xs, ys = grid.centers()
    total = np.zeros(grid.shape, dtype=np.int64)
    for a, b in runs(on):  # pass by pass
        one = np.zeros_like(on)
        one[a:b] = True
        mine = pass_counts(grid, xy, one, 3.0).reshape(grid.shape)
        exact = coverage_counts(grid, [SprayTrack(0, xy, one, 3.0)])
        assert np.all(mine <= exact)  # discs at samples lie inside the capsules
        # What the stamps miss lies within one stamping step (the 0.2 m raster cell) of the rim.
        ii, jj = np.nonzero(mine != exact)
        gap = np.hypot(xs[jj][:, None] - xy[None, a:b, 0], ys[ii][:, None] - xy[None, a:b, 1])
        assert np.all(np.min(gap, axis=1, initial=np.inf) >= 3.0 - 0.2)
        total += mine
    np.testing.assert_array_equal(stamped, total)  # a cell counts each pass that covers it once


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_envelope_is_the_max_of_its_bumps(seed: int) -> None:
    rng = np.random.default_rng(seed)
    coord = np.cumsum(rng.uniform(0.01, 0.2, 300))
    req = np.where(rng.random(300) < 0.2, rng.uniform(0.0, 5.0, 300), 0.0)
    out = envelope(req, coord, 2.5, 1.0, 1.5)
    cols = np.flatnonzero(req > 0)
    w = np.maximum.reduce([np.full(cols.size, 1.0), req[cols] * 1.5 / 2.5, np.sqrt(6.0 * req[cols] / 1.5)])
    u = np.minimum(np.abs(coord[:, None] - coord[cols][None, :]) / w[None, :], 1.0)
    ref = np.max(req[cols][None, :] * (1.0 - u * u * (3.0 - 2.0 * u)), axis=1, initial=0.0)
    np.testing.assert_allclose(out, np.maximum(ref, req), rtol=0, atol=1e-12)
    assert np.all(out >= req)
    assert out.max(initial=0.0) <= req.max(initial=0.0) + 1e-12


@settings(max_examples=20, deadline=None)
@given(st.floats(10.0, 34.0), st.floats(36.0, 42.0), st.floats(0.8, 2.5), st.floats(0.5, 0.95), st.booleans())
def test_window_kernel_gives_the_reference_flags(px: float, py: float, radius: float, fraction: float,
                                                  two: bool) -> None:
    # A pole near lane 39 (lanes 33, 39, 45), the middle drone dipping below it; with ``two``
    # the upper drone dips above a second pole as well, so two detours share the window.
    obstacles = [{"name": "p", "center": [px, py], "radius_m": radius}]
    if two:
        obstacles.append({"name": "q", "center": [44.0 - px, 44.5], "radius_m": 1.0})
    fld = field_from_dict({"name": "poles", "keepout_margin_m": 1.0, "boundary": [[0, 30], [44, 30], [44, 48], [0, 48]],
                           "obstacles": obstacles})
    x = np.arange(-6.0, 50.0, 0.05)
    r = radius + 1.25
    lanes = [np.full_like(x, 33.0), np.full_like(x, 39.0), np.full_like(x, 45.0)]
    dip = np.abs(x - px) < r
    lanes[1][dip] = np.minimum(39.0, py - np.sqrt(r * r - (x[dip] - px) ** 2))
    if two:
        up = np.abs(x - (44.0 - px)) < 2.25
        lanes[2][up] = np.maximum(45.0, 44.5 + np.sqrt(2.25**2 - (x[up] - (44.0 - px)) ** 2))
    xy = np.stack([np.stack([x, lane], 1) for lane in lanes])
    spray = np.ones(xy.shape[:2], dtype=np.bool_)
    spray[:, x > 47.0] = False
    detour = np.abs(xy[..., 1] - np.array([33.0, 39.0, 45.0])[:, None]) > 1e-3
    kernel = section_control(fld, xy, spray, detour, radius_m=3.0, min_new_fraction=fraction)
    window_flags = section.window_flags
    try:
        section.window_flags = section.window_reference
        reference = section_control(fld, xy, spray, detour, radius_m=3.0, min_new_fraction=fraction)
    finally:
        section.window_flags = window_flags
    np.testing.assert_array_equal(kernel, reference)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans())
def test_pruned_bumps_give_every_bumps_max(seed: int, smooth: bool) -> None:
    rng = np.random.default_rng(seed)
    m = 400
    coord = np.cumsum(rng.uniform(0.0, 0.1, m))  # repeated coordinates too
    if smooth:  # a detour's requirement: one chord-shaped hump
        x = np.linspace(-1.5, 1.5, m)
        req = np.where(np.abs(x) < 1.0, rng.uniform(1.0, 9.0) * np.sqrt(np.maximum(1.0 - x * x, 0.0)), 0.0)
    else:
        req = np.where(rng.random(m) < 0.3, rng.uniform(0.0, 5.0, m), 0.0)
    cols = np.flatnonzero(req > 0.0)
    widths = bump_half_width(req[cols], 2.5, 1.0, 1.5)
    pruned, every = np.zeros(m), np.zeros(m)
    _bump_max(coord, cols, req[cols], widths, pruned)
    _bump_max_every(coord, cols, req[cols], widths, every)
    np.testing.assert_allclose(pruned, every, rtol=0.0, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.0, 0.3), st.integers(0, 50))
def test_a_straight_stretch_lies_within_the_tolerance_of_its_segment(seed: int, bend: float, k: int) -> None:
    from agri_formation.capsule_kernels import STRAIGHT_TOLERANCE_M, straight_end

    rng = np.random.default_rng(seed)
    s = np.cumsum(rng.uniform(0.01, 0.08, 300))
    heading = bend * np.where(s > rng.uniform(0.0, 10.0), s - s[0], 0.0) ** 2 / 10.0  # straight, then a bend
    xy = np.stack([np.cumsum(np.cos(heading) * 0.05), np.cumsum(np.sin(heading) * 0.05)], axis=1)
    xy += rng.normal(0.0, 2e-4, xy.shape)  # planner-like wobble
    on = np.ones(s.size, dtype=np.bool_)
    on[rng.integers(k + 1, s.size):] = rng.random() < 0.5  # maybe the pass ends
    m = straight_end(np.ascontiguousarray(xy), on, k, STRAIGHT_TOLERANCE_M)
    assert k <= m < s.size
    assert np.all(on[k:m + 1])
    if m > k:
        a, b = xy[k], xy[m]
        d = (b - a) / np.linalg.norm(b - a)
        rel = xy[k:m + 1] - a
        along = rel @ d
        across = rel[:, 0] * d[1] - rel[:, 1] * d[0]
        assert np.all(np.abs(across) <= STRAIGHT_TOLERANCE_M * (1 + 1e-9))
        assert np.all(along >= -1e-12)
        assert np.all(along <= along[-1] + 1e-12)

"""The section-control raster kernels against their plain forms: the window raster, the
first/last covering probe, the per-probe new share, cell for cell; and the references'
``np.gradient`` and the mission legs' kernels."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_common.coverage import make_grid
from agri_common.field import field_from_dict
from agri_formation.diff_kernels import gradient_kernel
from agri_formation.kernels import leg_kernel
from agri_formation.raster_kernels import first_last_probe, new_share
from agri_formation.window_raster import window_grid


def _field(seed: int) -> object:
    rng = np.random.default_rng(seed)
    angles = np.arange(7) * 2.0 * np.pi / 7 + rng.uniform(0.0, 0.5, 7)  # a star around (25, 20): may be concave
    radii = rng.uniform(12.0, 18.0, 7)
    ring = np.stack([25 + radii * np.cos(angles), 20 + radii * np.sin(angles)], axis=1)
    return field_from_dict({
        "name": "poly", "boundary": ring.tolist(), "keepout_margin_m": 0.5,
        "obstacles": [{"name": "o", "center": [25.0, 20.0], "radius_m": float(rng.uniform(0.5, 4.0))}],
        "no_spray_zones": [[[20, 14], [23, 14], [23, 17], [20, 17]]],
    })


def _covers(grid: object, probes: np.ndarray, r: float) -> np.ndarray:
    """(M, cells) whether probe k's disc covers each cell's centre (the kernels' disc rule)."""
    xs, ys = grid.centers()  # type: ignore[attr-defined]
    gx, gy = np.meshgrid(xs, ys)
    return np.stack([((gx - px) ** 2 + (gy - py) ** 2 <= r * r).ravel() for px, py in probes])


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from([0.1, 0.2]))
def test_window_grid_is_make_grids_window(seed: int, res: float) -> None:
    fld = _field(seed)
    rng = np.random.default_rng(seed)
    x0, y0 = rng.uniform(-5.0, 35.0), rng.uniform(-5.0, 25.0)
    box = (x0, y0, x0 + rng.uniform(1.0, 20.0), y0 + rng.uniform(1.0, 20.0))
    want = make_grid(fld, res, bounds_m=box)  # type: ignore[arg-type]
    got = window_grid(fld, res, box)  # type: ignore[arg-type]
    assert (got.x0_m, got.y0_m, got.shape) == (want.x0_m, want.y0_m, want.shape)
    np.testing.assert_array_equal(got.in_field, want.in_field)
    np.testing.assert_array_equal(got.excluded, want.excluded)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_first_last_probe_and_new_share_match_brute_force(seed: int) -> None:
    rng = np.random.default_rng(seed)
    fld = field_from_dict({"name": "box", "boundary": [[0, 0], [30, 0], [30, 20], [0, 20]]})
    grid = make_grid(fld, 0.2, pad_m=2.0)
    t = np.linspace(0.0, 1.0, int(rng.integers(2, 120)))
    pts = rng.uniform([3, 3], [27, 17], size=(4, 2))  # a path that may turn back on itself
    probes = np.stack([np.interp(t, np.linspace(0, 1, 4), pts[:, k]) for k in range(2)], axis=1)
    cover = _covers(grid, probes, 3.0)
    m = probes.shape[0]
    k = np.arange(m)[:, None]
    first, last = first_last_probe(grid, probes, 3.0)
    np.testing.assert_array_equal(first, np.where(cover, k, m).min(axis=0))
    np.testing.assert_array_equal(last, np.where(cover, k, -1).max(axis=0))
    sprayable = rng.random(cover.shape[1]) < 0.9
    covered = rng.random(cover.shape[1]) < 0.5
    n_sp = (cover & sprayable).sum(axis=1)
    n_new = (cover & sprayable & ~covered).sum(axis=1)
    want = np.where(n_sp > 0, n_new / np.maximum(n_sp, 1), 0.0)
    np.testing.assert_allclose(new_share(grid, probes, 3.0, sprayable, covered), want, rtol=1e-12, atol=0)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans())
def test_gradient_kernel_is_numpys_gradient(seed: int, uniform: bool) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 80))
    t = np.arange(n) * 0.01 if uniform else np.cumsum(rng.uniform(1e-3, 1.0, n))
    f = rng.normal(size=n)
    out = np.empty(n)
    gradient_kernel(f, t, out)
    np.testing.assert_array_equal(out, np.gradient(f, t))


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_leg_kernel_is_numpys_broadcast(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(1, 6)), int(rng.integers(1, 300))
    a, b = rng.uniform(-100, 100, (n, 3)), rng.uniform(-100, 100, (n, 3))
    lam = np.sort(rng.random(m))
    out = np.empty((n, m, 3))
    leg_kernel(a, b, lam, out)
    np.testing.assert_array_equal(out, a[:, None, :] + lam[None, :, None] * (b - a)[:, None, :])


def _boxes_reference(xy: np.ndarray, mask: np.ndarray, pad: float, r: float) -> tuple[list[list[float]], list[
        tuple[int, int]]]:
    """The runs' padded boxes merged pair by pair, and the columns of their reaches, in Python."""
    boxes: list[list[float]] = []
    for i in range(mask.shape[0]):
        for k in range(mask.shape[1]):
            if mask[i, k]:
                x, y = float(xy[i, k, 0]), float(xy[i, k, 1])
                if k == 0 or not mask[i, k - 1]:
                    boxes.append([x, y, x, y])
                else:
                    b = boxes[-1]
                    boxes[-1] = [min(b[0], x), min(b[1], y), max(b[2], x), max(b[3], y)]
    boxes = [[b[0] - pad, b[1] - pad, b[2] + pad, b[3] + pad] for b in boxes]
    merged = True
    while merged:
        merged = False
        for u in range(len(boxes)):
            for v in range(u + 1, len(boxes)):
                A, B = boxes[u], boxes[v]
                if A[0] <= B[2] and B[0] <= A[2] and A[1] <= B[3] and B[1] <= A[3]:
                    boxes[u] = [min(A[0], B[0]), min(A[1], B[1]), max(A[2], B[2]), max(A[3], B[3])]
                    del boxes[v]
                    merged = True
                    break
            if merged:
                break
    cols = []
    for b in boxes:
        x, y = xy[..., 0], xy[..., 1]
        hit = np.flatnonzero(np.any((x >= b[0] - r) & (x <= b[2] + r) & (y >= b[1] - r) & (y <= b[3] + r), axis=0))
        cols.append((int(hit[0]), int(hit[-1]) + 1) if hit.size else (0, 0))
    return boxes, cols


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_window_boxes_merge_and_columns_match_python(seed: int) -> None:
    from agri_formation.window_raster import window_boxes

    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(1, 5)), int(rng.integers(1, 120))
    xy = np.cumsum(rng.normal(0.0, 1.0, (n, m, 2)), axis=1)
    mask = rng.random((n, m)) < rng.uniform(0.0, 0.3)
    pad, r = float(rng.uniform(0.0, 3.0)), float(rng.uniform(0.0, 3.0))
    boxes, cols = window_boxes(xy, mask, pad, r)
    want_boxes, want_cols = _boxes_reference(xy, mask, pad, r)
    assert boxes.tolist() == want_boxes
    assert [tuple(c) for c in cols.tolist()] == want_cols

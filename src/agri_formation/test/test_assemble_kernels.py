"""The fan-out's assembly kernels against their numpy forms."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_formation.assemble_kernels import masks_kernel, unwrap_kernel, yaw_kernel


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 50), st.integers(0, 20), st.integers(0, 20))
def test_yaw_kernel_is_the_numpy_form(seed: int, m: int, n_pre: int, n_post: int) -> None:
    rng = np.random.default_rng(seed)
    yaw_mid = np.cumsum(rng.normal(0.0, 1.5, m)) + rng.uniform(-20.0, 20.0)
    t = np.cumsum(rng.uniform(0.005, 0.02, n_pre + m + n_post))
    yaw_u = np.concatenate([np.full(n_pre, yaw_mid[0]), yaw_mid, np.full(n_post, yaw_mid[-1])])
    yaw, rate = np.empty_like(t), np.full_like(t, np.nan)
    yaw_kernel(yaw_mid, n_pre, n_post, t, yaw, rate)
    want_rate = np.gradient(yaw_u, t) if t.size > 2 else np.zeros_like(t)
    np.testing.assert_allclose(rate, want_rate, rtol=1e-12, atol=1e-12)
    want = np.angle(np.exp(1j * yaw_u))
    assert np.all((yaw >= -np.pi) & (yaw <= np.pi))
    # the same angle (within rounding; +-pi are one angle)
    np.testing.assert_allclose(np.angle(np.exp(1j * (yaw - want))), 0.0, atol=1e-12)
    inside = np.abs(yaw_u) < np.pi
    np.testing.assert_array_equal(yaw[inside], yaw_u[inside])


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 60), st.floats(0.01, 4.0))
def test_unwrap_kernel_is_np_unwrap_or_declines(seed: int, m: int, step: float) -> None:
    rng = np.random.default_rng(seed)
    p = np.angle(np.exp(1j * np.cumsum(rng.normal(0.0, step, m))))
    out = np.full(m, np.nan)
    if unwrap_kernel(p, out):
        np.testing.assert_array_equal(out, np.unwrap(p))
    else:
        assert np.any(np.abs(np.diff(p)) >= np.pi)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 6), st.integers(1, 40), st.integers(0, 10))
def test_masks_kernel_is_the_numpy_form(seed: int, n: int, m: int, n_pre: int) -> None:
    rng = np.random.default_rng(seed)
    offsets = np.arange(n) * 6.0
    lateral = offsets[:, None] + np.where(rng.random((n, m)) < 0.5, 0.0, rng.normal(0.0, 0.01, (n, m)))
    spray_mid = rng.random((n, m)) < 0.5
    total = n_pre + m + int(rng.integers(0, 10))
    detour, spray = np.ones((n, total), dtype=np.bool_), np.ones((n, total), dtype=np.bool_)
    got = masks_kernel(lateral, offsets, 1e-3, spray_mid, n_pre, detour, spray)
    want_detour = np.zeros((n, total), dtype=np.bool_)
    want_detour[:, n_pre:n_pre + m] = np.abs(lateral - offsets[:, None]) > 1e-3
    want_spray = np.zeros((n, total), dtype=np.bool_)
    want_spray[:, n_pre:n_pre + m] = spray_mid
    np.testing.assert_array_equal(detour, want_detour)
    np.testing.assert_array_equal(spray, want_spray)
    assert got == bool(np.any(want_detour[:, n_pre:n_pre + m] & spray_mid))

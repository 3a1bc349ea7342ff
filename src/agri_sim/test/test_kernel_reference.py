"""The numba kernels against the pure-numpy reference (same maths, to 1e-12)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_common.vehicle import VehicleParams
from agri_sim import kernels
from agri_sim.disturbance import DisturbanceConfig, DisturbanceProcess
from agri_sim.dynamics import NX, PlantParams
from agri_sim.reference import advance_reference


def _random_state(rng: np.random.Generator, n: int, vp: VehicleParams) -> np.ndarray:
    x = np.zeros((n, NX))
    x[:, 0:3] = rng.uniform(-20, 20, (n, 3))
    x[:, 2] = rng.uniform(0.5, 10, n)
    x[:, 3:6] = rng.uniform(-5, 5, (n, 3))
    x[:, 6:8] = rng.uniform(-0.6, 0.6, (n, 2))
    x[:, 8] = rng.uniform(-3, 3, n)
    x[:, 9:12] = rng.uniform(-2, 2, (n, 3))
    x[:, 12] = rng.uniform(0, vp.tank_volume_l, n)
    x[:, 13] = rng.uniform(0, vp.max_thrust_n, n)
    x[:, 14:17] = rng.uniform(-50, 50, (n, 3))
    return x


@pytest.mark.parametrize("tau_s", [0.0, 0.03])
@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 70))
def test_kernel_matches_numpy_reference(tau_s: float, seed: int, n: int) -> None:
    vp = dataclasses.replace(VehicleParams(), motor_time_constant_s=tau_s)
    params = PlantParams.from_vehicle(vp)
    rng = np.random.default_rng(seed)
    x = _random_state(rng, n, vp)
    x[0, 2] = 0.01  # one drone about to touch the ground
    x[0, 5] = -3.0
    landed = rng.uniform(size=n) < 0.3
    cmd = np.column_stack([rng.uniform(-100, 1000, n), rng.uniform(-200, 200, (n, 3)), rng.uniform(0, 1, n)])
    dist = DisturbanceProcess(DisturbanceConfig(seed=seed), n)
    gust = dist.gust.copy()
    gust[:, 0] = rng.uniform(-0.5, 0.05, n)  # gusts active during the period
    noise = dist.noise(0)
    turb = rng.normal(0.0, 1.0, (10, 3, n))  # any turbulence samples are added to the wind
    work = kernels.new_work()
    xk, lk, ck = x.copy(), landed.copy(), np.zeros(n)
    xr, lr, cr = x.copy(), landed.copy(), np.zeros(n)
    for period in range(3):
        t0 = period * 0.01
        kernels.advance(xk, lk, cmd, gust, dist.steady, turb, noise, t0, 0.001, 10, params.vector, ck, work)
        advance_reference(xr, lr, cmd, gust, dist.steady, turb, noise, t0, 0.001, 10, params, cr)
    np.testing.assert_array_equal(lk, lr)
    np.testing.assert_allclose(xk, xr, rtol=0, atol=1e-12 * max(1.0, float(np.abs(xr).max())))
    np.testing.assert_allclose(ck, cr, rtol=0, atol=1e-12)


@pytest.mark.parametrize(("rate_lo", "rate_hi"), [(12.0, 28.0), (100.0, 250.0)])
@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(1, 40))
def test_kernel_matches_reference_in_fast_spins_and_short_gusts(rate_lo: float, rate_hi: float, seed: int,
                                                                n: int) -> None:
    """The fall-backs: a yaw rate of 12-28 rad/s moves yaw by 0.12-0.28 rad within a control period,
    beyond FAST_DELTA_MAX (the fused path's polynomials), so the staged path redoes those substeps;
    100-250 rad/s moves it by 1-2.5 rad, beyond TRIG_DELTA_MAX too (where the polynomials would be
    off by up to 1e-8: exact trig); and 20-60 ms gusts sweep their phase too fast for them."""
    vp = VehicleParams()
    params = PlantParams.from_vehicle(vp)
    rng = np.random.default_rng(seed)
    x = _random_state(rng, n, vp)
    x[:, 6:8] = rng.uniform(-0.05, 0.05, (n, 2))
    x[:, 9:11] = rng.uniform(-5.0, 5.0, (n, 2))
    x[:, 11] = rng.uniform(rate_lo, rate_hi, n) * rng.choice([-1.0, 1.0], n)
    landed = np.zeros(n, dtype=bool)
    cmd = np.column_stack([rng.uniform(0, 800, n), np.zeros((n, 3)), np.ones(n)])
    dist = DisturbanceProcess(DisturbanceConfig(seed=seed), n)
    gust = dist.gust.copy()
    gust[:, 0] = rng.uniform(-0.01, 0.005, n)
    gust[:, 1] = rng.uniform(0.02, 0.06, n)
    turb = np.zeros((10, 3, n))
    noise = dist.noise(0)
    work = kernels.new_work()
    xk, lk, ck = x.copy(), landed.copy(), np.zeros(n)
    xr, lr, cr = x.copy(), landed.copy(), np.zeros(n)
    kernels.advance(xk, lk, cmd, gust, dist.steady, turb, noise, 0.0, 0.001, 10, params.vector, ck, work)
    advance_reference(xr, lr, cmd, gust, dist.steady, turb, noise, 0.0, 0.001, 10, params, cr)
    bound = kernels.FAST_DELTA_MAX if rate_hi < 50.0 else 3 * kernels.TRIG_DELTA_MAX
    assert np.all(np.abs(xr[:, 11] * 0.01) > bound)  # the fall-back was needed
    np.testing.assert_allclose(xk, xr, rtol=0, atol=1e-12 * max(1.0, float(np.abs(xr).max())))

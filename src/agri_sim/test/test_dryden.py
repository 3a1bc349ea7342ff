"""Dryden turbulence: exact discretisation, closed-form variance and spectrum, seeded streams."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_common.types import ControlCommand
from agri_common.vehicle import VehicleParams
from agri_sim.disturbance import DisturbanceConfig, DisturbanceProcess
from agri_sim.dryden import DrydenFilter, low_altitude_scales, psd_one_sided
from agri_sim.errors import SimConfigError
from agri_sim.fleet import FleetSim

DRYDEN = DisturbanceConfig(gust_model="dryden")


def _states(cfg: DisturbanceConfig, airspeed_mps: np.ndarray) -> np.ndarray:
    """(n, 17) states flying at ``airspeed_mps`` (n,) through the air (against the mean wind)."""
    x = np.zeros((len(airspeed_mps), 17))
    x[:, 3:6] = cfg.steady_wind_mps()
    x[:, 3] -= airspeed_mps
    return x


def _series(cfg: DisturbanceConfig, n: int, steps: int, airspeed_mps: float = 4.0) -> np.ndarray:
    """(steps, n, 3) turbulence at the first substep of each control step (100 Hz), every drone
    at one constant airspeed."""
    proc = DisturbanceProcess(cfg, n)
    x = _states(cfg, np.full(n, airspeed_mps))
    return np.array([proc.turbulence(k, x)[0].T.copy() for k in range(steps)])


def test_low_altitude_scales_follow_mil_f_8785c() -> None:
    lengths, ratio = low_altitude_scales(5.0)
    h_ft = 5.0 / 0.3048
    assert lengths[2] == pytest.approx(5.0)  # L_w = h
    assert lengths[0] == lengths[1] == pytest.approx(h_ft / (0.177 + 0.000823 * h_ft) ** 1.2 * 0.3048)
    assert ratio == pytest.approx((0.177 + 0.000823 * h_ft) ** 0.4)
    with pytest.raises(SimConfigError, match="1000 ft"):
        low_altitude_scales(400.0)


@pytest.mark.parametrize("dt_s", [0.001, 0.01, 0.5])
def test_discretisation_reproduces_the_continuous_autocovariance_exactly(dt_s: float) -> None:
    """C Phi^k P C^T against the closed-form Dryden autocovariances at lags k dt:
    R_u(tau) = s^2 exp(-V tau / L), R_v(tau) = s^2 (1 - V tau / (2 L)) exp(-V tau / L)."""
    f = DRYDEN.dryden_filter(dt_s, 4.0)
    np.testing.assert_allclose(f.output_variance(), f.sigma_mps**2, rtol=1e-10)
    cov = f.p_inf
    for k in range(0, 400, 7):
        tau = k * dt_s
        lag = np.diag(f.C @ np.linalg.matrix_power(f.phi, k) @ cov @ f.C.T)
        x = f.airspeed_mps * tau / f.length_m
        closed = f.sigma_mps**2 * np.exp(-x) * np.array([1.0, 1.0 - x[1] / 2.0, 1.0 - x[2] / 2.0])
        np.testing.assert_allclose(lag, closed, rtol=0, atol=1e-10 * float(np.max(f.sigma_mps**2)))
    # the one-step noise makes the stationary covariance invariant: P = Phi P Phi^T + Q_d
    np.testing.assert_allclose(f.phi @ cov @ f.phi.T + f.chol_q @ f.chol_q.T, cov, atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(altitude_m=st.floats(1.0, 300.0), airspeed_mps=st.floats(0.5, 30.0), dt_s=st.floats(1e-4, 0.2),
       sigma_mps=st.floats(0.05, 5.0))
def test_any_discretisation_keeps_the_closed_form_variance(altitude_m: float, airspeed_mps: float, dt_s: float,
                                                          sigma_mps: float) -> None:
    """For any altitude, airspeed, step and intensity: the output variance is sigma^2 (the
    spectra's integral), the one-step recursion keeps the stationary covariance, and the
    lag-one correlation of u is exp(-V dt / L_u)."""
    lengths, ratio = low_altitude_scales(altitude_m)
    sigma = np.array([sigma_mps, sigma_mps, sigma_mps * ratio])
    f = DrydenFilter.build(sigma, lengths, airspeed_mps, dt_s)
    np.testing.assert_allclose(f.output_variance(), sigma**2, rtol=1e-8)
    cov = f.p_inf
    np.testing.assert_allclose(f.phi @ cov @ f.phi.T + f.chol_q @ f.chol_q.T, cov, rtol=0,
                               atol=1e-9 * float(np.abs(cov).max()))
    lag1 = (f.C @ f.phi @ cov @ f.C.T)[0, 0] / sigma[0] ** 2
    assert lag1 == pytest.approx(math.exp(-airspeed_mps * dt_s / lengths[0]), rel=1e-8)


def test_long_sample_variance_and_spectrum_match_the_closed_form() -> None:
    """20 drones x 400 s at 100 Hz. Tolerances from the estimator's spread: the sample
    variance of a process with correlation time T over D seconds has a relative standard
    deviation of about sqrt(2 T / D): 5 % for u, v (T = 9.1 s, D = 8000 s), 1.8 % for w
    (T = 1.25 s); we allow 3 of them (15 %, 15 %, 6 %)."""
    cfg = DRYDEN
    f = cfg.dryden_filter(0.001, 4.0)
    turb = _series(cfg, 20, 40_000)
    var = turb.var(axis=0).mean(axis=0)  # ENU x = u (wind along +x), y = v, z = w
    for axis, rtol in ((0, 0.15), (1, 0.15), (2, 0.06)):
        assert var[axis] == pytest.approx(f.sigma_mps[axis] ** 2, rel=rtol), (axis, var, f.sigma_mps**2)
    # Welch PSD (one-sided per Hz -> one-sided per rad/s: divide by 2 pi), averaged over bands of
    # about 40 bins x 20 drones x 19 segments each, against the closed-form spectra (10 %)
    for axis, longitudinal in ((0, True), (2, False)):
        freq_hz, pxx = scipy.signal.welch(turb[:, :, axis], fs=100.0, nperseg=4096, axis=0)
        psd = pxx.mean(axis=1) / (2.0 * math.pi)
        omega = 2.0 * math.pi * freq_hz
        model = psd_one_sided(omega, f.sigma_mps[axis], f.length_m[axis], f.airspeed_mps, longitudinal)
        for lo, hi in ((0.5, 3.0), (3.0, 10.0), (10.0, 30.0)):
            band = (omega >= lo) & (omega < hi)
            assert psd[band].mean() == pytest.approx(model[band].mean(), rel=0.10), (axis, lo, hi)


def test_seeded_streams_are_deterministic_per_drone_and_differ_with_the_seed() -> None:
    a = _series(DisturbanceConfig(gust_model="dryden", seed=4), 3, 600)
    b = _series(DisturbanceConfig(gust_model="dryden", seed=4), 3, 600)
    c = _series(DisturbanceConfig(gust_model="dryden", seed=5), 3, 600)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c, atol=1e-3)
    assert not np.allclose(a[:, 0], a[:, 1], atol=1e-3)  # each drone has its own stream
    five = _series(DisturbanceConfig(gust_model="dryden", seed=4), 5, 600)
    np.testing.assert_array_equal(five[:, :3], a)  # drone i's stream does not depend on the fleet size
    assert np.all(a != 0.0)


def test_default_intensity_makes_gusts_reach_about_five_mps_over_the_mission() -> None:
    """Wind 3 m/s, gusts to 5 m/s: the largest wind speed over a 234 s mission, median of 9 seeds."""
    peaks = []
    for seed in range(9):
        cfg = DisturbanceConfig(gust_model="dryden", seed=seed)
        w = _series(cfg, 1, 23_400)[:, 0] + cfg.steady_wind_mps()
        peaks.append(float(np.hypot(w[:, 0], w[:, 1]).max()))
    assert 4.6 <= float(np.median(peaks)) <= 5.4


def _fly(cfg: DisturbanceConfig, steps: int = 200) -> np.ndarray:
    vp = VehicleParams()
    sim = FleetSim(vp, cfg, 2, [[0, 0, 5.0], [6, 0, 5.0]])
    hover = ControlCommand(thrust_world_n=np.zeros(3), collective_thrust_n=vp.hover_thrust_n(16.0),
                           moment_body_nm=np.zeros(3), attitude_setpoint_rad=np.zeros(3))
    for _ in range(steps):
        sim.step([hover] * 2)
    return sim.state_array()


def test_fleet_with_dryden_is_bit_identical_for_a_seed_and_feels_the_turbulence() -> None:
    base = {"gust_model": "dryden", "dv_max_mps2": 0.0, "domega_max_radps2": 0.0}
    a, b = _fly(DisturbanceConfig(seed=8, **base)), _fly(DisturbanceConfig(seed=8, **base))  # type: ignore[arg-type]
    np.testing.assert_array_equal(a, b)
    c = _fly(DisturbanceConfig(seed=9, **base))  # type: ignore[arg-type]
    steady = _fly(DisturbanceConfig(seed=8, gusts_enabled=False, dv_max_mps2=0.0, domega_max_radps2=0.0))
    assert not np.allclose(a, c)
    assert np.abs(a[:, 3:6] - steady[:, 3:6]).max() > 1e-3  # the drag sees the turbulent air


def test_fleet_wind_reports_steady_plus_turbulence() -> None:
    sim = FleetSim(VehicleParams(), DisturbanceConfig(seed=1, gust_model="dryden"), 1, [[0, 0, 5.0]])
    w0 = sim.wind_mps()
    assert np.all(w0[0] != sim.disturbance.steady_wind_mps())
    assert abs(w0[0, 0] - 3.0) < 5.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"gust_model": "von_karman"}, "gust_model"),
        ({"dryden_min_airspeed_mps": 0.0}, "dryden_min_airspeed_mps"),
        ({"dryden_peak_factor": -1.0}, "dryden_peak_factor"),
        ({"gust_model": "dryden", "dryden_altitude_m": 500.0}, "1000 ft"),
    ],
)
def test_bad_dryden_config_is_refused(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(SimConfigError, match=match):
        DisturbanceConfig(**kwargs)  # type: ignore[arg-type]

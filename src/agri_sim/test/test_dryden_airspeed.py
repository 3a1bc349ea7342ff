"""Dryden turbulence at each drone's own airspeed: the closed-form step against Van Loan,
the frozen field sampled at the distances flown, the floor, a changing airspeed."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_common.types import ControlCommand
from agri_common.vehicle import VehicleParams
from agri_sim.disturbance import DisturbanceConfig, DisturbanceProcess
from agri_sim.dryden import DrydenFilter, low_altitude_scales, step_coefficients
from agri_sim.errors import SimConfigError
from agri_sim.fleet import FleetSim

DRYDEN = DisturbanceConfig(gust_model="dryden")
C_V = np.array([[0.5, 0.5 * math.sqrt(3.0)]])
"""Output row of the normalised second-order filter, per unit sigma."""


def _normalised(eps_u: float, eps_vw: float) -> tuple[float, float, np.ndarray, np.ndarray]:
    c = step_coefficients(eps_u, eps_vw)
    phi = np.array([[c[2], c[3]], [c[4], c[5]]])
    chol = np.array([[c[6], 0.0], [c[7], c[8]]])
    return float(c[0]), float(c[1]), phi, chol


def _states(airspeed_mps: np.ndarray, cfg: DisturbanceConfig = DRYDEN) -> np.ndarray:
    x = np.zeros((len(airspeed_mps), 17))
    x[:, 3:6] = cfg.steady_wind_mps()
    x[:, 3] -= airspeed_mps
    return x


@pytest.mark.parametrize("airspeed_mps", [1.0, 4.0, 12.0, 40.0])
@pytest.mark.parametrize("dt_s", [0.001, 0.01, 0.5])
def test_closed_form_step_has_the_van_loan_autocovariance(airspeed_mps: float, dt_s: float) -> None:
    """The normalised closed-form step and the Van Loan discretisation of the filters at the same
    airspeed give the same output autocovariance at every lag (to 1e-12 of sigma^2)."""
    f = DRYDEN.dryden_filter(dt_s, airspeed_mps)
    eps = airspeed_mps * dt_s / f.length_m
    a_u, b_u, phi_v, chol_v = _normalised(float(eps[0]), float(eps[1]))
    _, _, phi_w, _ = _normalised(float(eps[0]), float(eps[2]))
    np.testing.assert_allclose(phi_v @ phi_v.T + chol_v @ chol_v.T, np.eye(2), rtol=0, atol=1e-14)
    assert a_u**2 + b_u**2 == pytest.approx(1.0, abs=1e-15)
    for k in range(0, 300, 11):
        van_loan = np.diag(f.C @ np.linalg.matrix_power(f.phi, k) @ f.p_inf @ f.C.T)
        closed = f.sigma_mps**2 * np.array([
            a_u**k, (C_V @ np.linalg.matrix_power(phi_v, k) @ C_V.T)[0, 0],
            (C_V @ np.linalg.matrix_power(phi_w, k) @ C_V.T)[0, 0]])
        np.testing.assert_allclose(closed, van_loan, rtol=0, atol=1e-12 * float(np.max(f.sigma_mps**2)))


@settings(max_examples=60, deadline=None)
@given(e1=st.floats(1e-7, 2.0), e2=st.floats(1e-7, 2.0))
def test_steps_compose_like_distances(e1: float, e2: float) -> None:
    """A step over eps_1 then eps_2 is the step over eps_1 + eps_2 (the frozen field sampled at the
    distances flown, whatever the airspeed of each step), and every step keeps unit covariance
    (series and closed form of the noise agree across SERIES_EPS_MAX)."""
    a1, _, p1, l1 = _normalised(e1, e1)
    a2, _, p2, l2 = _normalised(e2, e2)
    a12, _, p12, _ = _normalised(e1 + e2, e1 + e2)
    assert a1 * a2 == pytest.approx(a12, rel=1e-13)
    np.testing.assert_allclose(p2 @ p1, p12, rtol=0, atol=1e-13)
    for p, chol in ((p1, l1), (p2, l2)):
        np.testing.assert_allclose(p @ p.T + chol @ chol.T, np.eye(2), rtol=0, atol=2e-15)
        assert chol[0, 0] >= 0.0
        assert chol[1, 1] >= 0.0


def test_below_the_floor_every_airspeed_gives_the_floors_stream() -> None:
    cfg = DisturbanceConfig(gust_model="dryden", seed=3, dryden_min_airspeed_mps=1.5)
    out = []
    for v in (0.0, 0.7, 1.5):
        proc = DisturbanceProcess(cfg, 2)
        x = _states(np.full(2, v), cfg)
        out.append(np.array([proc.turbulence(k, x).copy() for k in range(300)]))
    np.testing.assert_array_equal(out[0], out[2])
    np.testing.assert_array_equal(out[1], out[2])
    faster = DisturbanceProcess(cfg, 2)
    x = _states(np.full(2, 6.0), cfg)
    assert not np.allclose(np.array([faster.turbulence(k, x).copy() for k in range(300)]), out[2])


def test_turbulence_follows_each_drones_changing_airspeed() -> None:
    """20 drones for 1200 s, the airspeed switching between 2 and 8 m/s every 20 s (drones 10-19
    in the opposite phase). Within each regime the sample autocorrelation at a time lag is the
    closed-form spatial correlation at the distance flown, R(V tau) / sigma^2, for u (first order,
    L_u = 36.6 m) and w (second order, L_w = 5 m); the variance does not depend on the airspeed.
    Tolerances: a few times the estimator's spread sqrt(2 T / D) (T the correlation time, D the
    regime's total duration, 12000 drone-seconds each)."""
    n, seg, n_seg = 20, 2000, 60  # control steps per segment (20 s), segments
    speeds = (2.0, 8.0)
    proc = DisturbanceProcess(DRYDEN, n)
    sigma, lengths = DRYDEN.dryden_intensities()
    turb = np.empty((seg * n_seg, n, 3))
    regime = np.empty((seg * n_seg, n), dtype=int)
    for s in range(n_seg):
        r = np.where(np.arange(n) < 10, s % 2, 1 - s % 2)
        x = _states(np.array(speeds)[r])
        for j in range(seg):
            k = s * seg + j
            turb[k] = proc.turbulence(k, x)[0].T
            regime[k] = r
    lags = {"u": (0, (100, 400)), "w": (2, (10, 25, 50))}  # control steps (0.01 s)
    for name, (axis, lag_steps) in lags.items():
        for ri, v in enumerate(speeds):
            sel = regime == ri
            var = float(np.mean(turb[:, :, axis][sel] ** 2))
            t_corr = lengths[axis] / v
            spread = math.sqrt(2.0 * t_corr / (seg * n_seg * n / 2 * 0.01))
            assert var == pytest.approx(sigma[axis] ** 2, rel=4 * spread + 0.02), (name, v, var)
            for lag in lag_steps:
                a, b = turb[:-lag, :, axis], turb[lag:, :, axis]
                both = sel[:-lag] & sel[lag:] & (regime[:-lag] == regime[lag:])
                rho = float(np.mean((a * b)[both])) / sigma[axis] ** 2
                xi = v * lag * 0.01 / lengths[axis]
                model = math.exp(-xi) if axis == 0 else (1.0 - xi / 2.0) * math.exp(-xi)
                assert rho == pytest.approx(model, abs=4 * spread + 0.02), (name, v, lag, rho, model)


def test_steps_must_come_one_by_one_with_states() -> None:
    proc = DisturbanceProcess(DRYDEN, 2)
    x = _states(np.full(2, 3.0))
    first = proc.turbulence(0, x).copy()
    np.testing.assert_array_equal(proc.turbulence(0), first)  # the same step again: no states needed
    with pytest.raises(SimConfigError, match="airspeeds"):
        proc.turbulence(1)
    with pytest.raises(SimConfigError, match="one by one"):
        proc.turbulence(3, x)


def test_fleet_feeds_each_drones_airspeed() -> None:
    """FleetSim's turbulence is the process's at the drones' own states: a drone hovering in the
    3 m/s wind sees the stream at 3 m/s, not at a fixed airspeed."""
    cfg = DisturbanceConfig(gust_model="dryden", seed=5, dv_max_mps2=0.0, domega_max_radps2=0.0)
    vp = VehicleParams()
    sim = FleetSim(vp, cfg, 2, [[0, 0, 5.0], [6, 0, 5.0]])
    proc = DisturbanceProcess(cfg, 2)
    hover = ControlCommand(thrust_world_n=np.zeros(3), collective_thrust_n=vp.hover_thrust_n(vp.initial_tank_l),
                           moment_body_nm=np.zeros(3), attitude_setpoint_rad=np.zeros(3))
    for k in range(50):
        np.testing.assert_array_equal(sim.wind_mps(), proc.wind(k * 0.01, sim.state_array()))
        sim.step([hover] * 2)
    lengths, _ = low_altitude_scales(cfg.dryden_altitude_m)
    assert isinstance(DrydenFilter.build(cfg.dryden_intensities()[0], lengths, 3.0, 0.001), DrydenFilter)

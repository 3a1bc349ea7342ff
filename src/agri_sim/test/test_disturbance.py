"""Disturbances: bounded gusts, seeded determinism, drag."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_common.types import ControlCommand
from agri_common.vehicle import VehicleParams
from agri_sim.disturbance import DisturbanceConfig, DisturbanceProcess
from agri_sim.errors import SimConfigError
from agri_sim.fleet import FleetSim


def _wind_series(cfg: DisturbanceConfig, n: int, t_end_s: float, dt_s: float = 0.05) -> np.ndarray:
    proc = DisturbanceProcess(cfg, n)
    out = []
    for t in np.arange(0.0, t_end_s, dt_s):
        proc.advance_to(float(t))
        out.append(proc.wind(float(t)))
    return np.array(out)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_wind_stays_within_steady_and_gust_peak(seed: int) -> None:
    cfg = DisturbanceConfig(seed=seed)
    w = _wind_series(cfg, 3, 120.0)
    speed = np.linalg.norm(w, axis=2)
    assert speed.max() <= cfg.gust_peak_mps + 1e-12
    assert speed.min() >= cfg.wind_speed_mps - (cfg.gust_peak_mps - cfg.wind_speed_mps) - 1e-12
    assert speed.max() > cfg.wind_speed_mps + 0.3 * (cfg.gust_peak_mps - cfg.wind_speed_mps) * 0.9
    assert np.all(w[:, :, 2] == 0.0)


def test_gusts_reach_five_mps_with_the_defaults() -> None:
    w = _wind_series(DisturbanceConfig(seed=11), 5, 300.0)
    assert np.linalg.norm(w, axis=2).max() > 4.8


def test_same_seed_same_gusts_other_seed_other_gusts_and_per_drone_streams() -> None:
    a = _wind_series(DisturbanceConfig(seed=5), 3, 60.0)
    b = _wind_series(DisturbanceConfig(seed=5), 3, 60.0)
    c = _wind_series(DisturbanceConfig(seed=6), 3, 60.0)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    assert not np.allclose(a[:, 0], a[:, 1])  # each drone has its own gusts
    five = _wind_series(DisturbanceConfig(seed=5), 5, 60.0)
    np.testing.assert_array_equal(five[:, :3], a)  # drone i's gusts do not depend on the fleet size


def test_random_disturbances_are_bounded_and_seeded() -> None:
    cfg = DisturbanceConfig(seed=2, dv_max_mps2=0.3, domega_max_radps2=0.7)
    p, q = DisturbanceProcess(cfg, 4), DisturbanceProcess(cfg, 4)
    rows = np.array([p.noise(k) for k in range(600)])
    np.testing.assert_array_equal(rows, np.array([q.noise(k) for k in range(600)]))
    assert np.abs(rows[:, :, :3]).max() <= 0.3
    assert np.abs(rows[:, :, 3:]).max() <= 0.7
    assert np.abs(rows[:, :, :3]).max() > 0.25
    with pytest.raises(SimConfigError, match="after step"):
        p.noise(10)


def _fly(seed: int, steps: int = 300) -> np.ndarray:
    vp = VehicleParams()
    sim = FleetSim(vp, DisturbanceConfig(seed=seed), 3, [[0, 0, 5.0], [6, 0, 5.0], [12, 0, 5.0]])
    hover = ControlCommand(thrust_world_n=np.zeros(3), collective_thrust_n=vp.hover_thrust_n(16.0),
                           moment_body_nm=np.zeros(3), attitude_setpoint_rad=np.zeros(3))
    for _ in range(steps):
        sim.step([hover] * 3)
    return sim.state_array()


def test_fleet_runs_are_bit_identical_for_a_seed_and_differ_for_another() -> None:
    np.testing.assert_array_equal(_fly(42), _fly(42))
    assert not np.allclose(_fly(42), _fly(43))


def test_seed_argument_overrides_the_config_seed() -> None:
    vp = VehicleParams()
    a = FleetSim(vp, DisturbanceConfig(seed=1), 1, [[0, 0, 5.0]], seed=9)
    assert a.disturbance.seed == 9


def test_drag_decelerates_a_coasting_drone_in_calm_air() -> None:
    vp = VehicleParams()
    calm_drag = DisturbanceConfig(wind_speed_mps=0.0, gusts_enabled=False, dv_max_mps2=0.0,
                                  domega_max_radps2=0.0)
    sims = [FleetSim(vp, cfg, 1, [[0, 0, 100.0]]) for cfg in (calm_drag, DisturbanceConfig.calm())]
    hover = ControlCommand(thrust_world_n=np.zeros(3), collective_thrust_n=vp.hover_thrust_n(16.0),
                           moment_body_nm=np.zeros(3), attitude_setpoint_rad=np.zeros(3))
    for sim in sims:
        sim._x[0, 3] = 10.0
        for _ in range(100):
            sim.step([hover])
    v_drag, v_free = sims[0].states()[0].velocity_mps[0], sims[1].states()[0].velocity_mps[0]
    assert v_free == pytest.approx(10.0, abs=1e-12)
    # dv/dt = -c v^2 / m  =>  v(t) = v0 / (1 + c v0 t / m)
    c, m = vp.drag_coeff_n_per_mps2[0], vp.full_mass_kg
    assert v_drag == pytest.approx(10.0 / (1.0 + c * 10.0 * 1.0 / m), rel=1e-3)


def test_wind_pushes_a_hovering_drone_downwind() -> None:
    vp = VehicleParams()
    cfg = DisturbanceConfig(wind_speed_mps=3.0, wind_direction_rad=math.pi / 2, gusts_enabled=False,
                            dv_max_mps2=0.0, domega_max_radps2=0.0)
    sim = FleetSim(vp, cfg, 1, [[0, 0, 100.0]])
    hover = ControlCommand(thrust_world_n=np.zeros(3), collective_thrust_n=vp.hover_thrust_n(16.0),
                           moment_body_nm=np.zeros(3), attitude_setpoint_rad=np.zeros(3))
    for _ in range(200):
        sim.step([hover])
    v = sim.states()[0].velocity_mps
    # relative air speed u = w - v obeys du/dt = -c u^2 / m  =>  v = w - w / (1 + c w t / m)
    c, m, w, t = vp.drag_coeff_n_per_mps2[1], vp.full_mass_kg, 3.0, sim.t_s
    assert v[1] == pytest.approx(w - w / (1.0 + c * w * t / m), rel=1e-6)
    assert abs(v[0]) < 1e-12


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"wind_speed_mps": -1.0}, "wind_speed_mps"),
        ({"gust_peak_mps": 2.0}, "gust_peak_mps"),
        ({"gust_duration_s": (0.0, 1.0)}, "gust_duration_s"),
        ({"gust_gap_s": (3.0, 2.0)}, "gust_gap_s"),
        ({"seed": -1}, "seed"),
        ({"dv_max_mps2": float("inf")}, "dv_max_mps2"),
    ],
)
def test_bad_disturbance_config_is_refused(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(SimConfigError, match=match):
        DisturbanceConfig(**kwargs)  # type: ignore[arg-type]

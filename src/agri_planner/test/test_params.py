"""Node parameters: Table 1 defaults and validation of every value."""

from __future__ import annotations

import math

import pytest

from agri_planner.errors import PlannerError
from agri_planner.params import PARAMS, defaults, planner_config
from agri_planner.planner import Method


def test_defaults_are_the_paper_scenario() -> None:
    cfg = planner_config({})
    assert cfg.method is Method.APF
    assert (cfg.apf.Rp_m, cfg.apf.rho0_m, cfg.apf.b, cfg.apf.a1, cfg.apf.a2, cfg.apf.delta_m) == (
        15.0, 0.5, 2.5, 1.5, 2.5, 0.1)
    assert cfg.route.swath_m == 30.0
    assert cfg.route.pass_angle_rad is None
    assert (cfg.time_law.speed_mps, cfg.time_law.accel_mps2, cfg.time_law.dt_s, cfg.time_law.altitude_m) == (
        4.0, 2.0, 0.01, 5.0)


def test_every_parameter_has_a_description_and_a_unique_name() -> None:
    names = [p.name for p in PARAMS]
    assert len(names) == len(set(names))
    assert all(p.description for p in PARAMS)
    assert set(defaults()) == set(names)


def test_pass_angle_in_degrees() -> None:
    assert planner_config({"pass_angle_deg": 90.0}).route.pass_angle_rad == pytest.approx(math.pi / 2)


@pytest.mark.parametrize(
    ("name", "value"),
    [("method", "rrt"), ("n_drones", 0), ("spray_radius_m", 0.0), ("speed_mps", -1.0), ("accel_mps2", math.inf),
     ("apf_rho0_m", 0.0), ("apf_b", math.nan), ("apf_mu", -1.0), ("apf_delta_m", 0.0), ("dt_s", 0.0)],
)
def test_invalid_values_are_rejected_with_their_name(name: str, value: object) -> None:
    with pytest.raises(PlannerError) as info:
        planner_config({name: value})
    assert name.removeprefix("apf_").split("_")[0] in str(info.value)

"""The default scenario sprays 40 % of the payload over the paper's mission (issue #5).

The mission is the formation's default plan of the paper's simulation field
(agri_planner + agri_formation, as the fleet flies it); skipped when those
packages are not installed.
"""

from __future__ import annotations

import numpy as np
import pytest

from agri_common.field import load_field
from agri_common.trajectory import Trajectory
from agri_common.vehicle import DEFAULT_MISSION_VALVE_OPEN_S, VehicleParams
from agri_sim.disturbance import DisturbanceConfig
from agri_sim.errors import SimConfigError
from agri_sim.flight import fly_hover_track
from agri_sim.spray import flow_for_fraction_l_per_min, valve_open_s

pytest.importorskip("agri_formation.fanout")
pytest.importorskip("agri_planner.planner")


@pytest.fixture(scope="module")
def mission() -> list[Trajectory]:
    from agri_formation.bench import _field_path
    from agri_formation.fanout import fan_out
    from agri_planner.planner import plan_leader

    field = load_field(_field_path())
    return list(fan_out(plan_leader(field).trajectory, field).trajectories)


def test_default_flow_is_the_one_that_sprays_40_percent_of_the_formation_mission(mission: list[Trajectory]) -> None:
    vp = VehicleParams()
    flow = flow_for_fraction_l_per_min(mission, vp.tank_volume_l, 0.40)
    assert vp.spray_flow_l_per_min == pytest.approx(flow, rel=0.05)  # 40 % +- 2 % of the tank
    mean_open = float(np.mean([valve_open_s(tr) for tr in mission]))
    assert mean_open == pytest.approx(DEFAULT_MISSION_VALVE_OPEN_S, rel=0.05)  # the number vehicle.py documents


def test_flying_the_default_mission_uses_40_percent_of_the_tank(mission: list[Trajectory]) -> None:
    vp = VehicleParams()
    log = fly_hover_track(mission, vp, DisturbanceConfig(seed=1))
    fraction = log.tank_used_l / vp.tank_volume_l
    assert float(np.mean(fraction)) == pytest.approx(0.40, abs=0.02)
    # each drone drains exactly at the flow while its valve is open (section control varies that time)
    np.testing.assert_allclose(log.tank_used_l, vp.spray_flow_l_per_min / 60.0 * log.valve_open_s, rtol=1e-9)
    assert np.all((fraction > 0.33) & (fraction < 0.47))
    assert log.all_landed


def test_flow_needs_a_sprayed_mission() -> None:
    with pytest.raises(SimConfigError, match="at least one"):
        flow_for_fraction_l_per_min([], 16.0, 0.4)

"""VehicleParams: defaults are physical and consistent; the YAML loader refuses bad files."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from agri_common.errors import VehicleParamsError
from agri_common.types import GRAVITY_MPS2
from agri_common.vehicle import DEFAULT_MISSION_VALVE_OPEN_S, VehicleParams, load_vehicle, vehicle_from_dict


def test_defaults_are_a_40_kg_sprayer_with_authority() -> None:
    vp = VehicleParams()
    assert 20.0 <= vp.dry_mass_kg <= vp.full_mass_kg <= 40.0
    assert vp.max_thrust_n / (vp.full_mass_kg * GRAVITY_MPS2) >= 2.0 - 1e-9
    j_full = vp.inertia_kgm2(vp.initial_tank_l)
    # the paper notes: the attitude SMC needs about +-50 rad/s^2 of roll/pitch acceleration
    assert vp.max_moment_nm[0] / j_full[0] >= 50.0
    assert vp.max_moment_nm[1] / j_full[1] >= 50.0
    # the default mission (valve open 142.8 s per drone on average) sprays 40 % of the tank;
    # agri_sim's test_spray_flow.py recomputes that time from the formation's plan
    sprayed_l = vp.spray_flow_l_per_min / 60.0 * DEFAULT_MISSION_VALVE_OPEN_S
    assert sprayed_l / vp.tank_volume_l == pytest.approx(0.40, abs=0.005)


@given(tank_l=st.floats(0.0, 16.0))
def test_mass_inertia_and_hover_follow_the_tank(tank_l: float) -> None:
    vp = VehicleParams()
    assert vp.mass_kg(tank_l) == pytest.approx(vp.dry_mass_kg + tank_l * vp.liquid_density_kg_per_l)
    assert vp.hover_thrust_n(tank_l) == pytest.approx(vp.mass_kg(tank_l) * GRAVITY_MPS2)
    j = vp.inertia_kgm2(tank_l)
    assert all(j[i] >= vp.inertia_dry_kgm2[i] for i in range(3))
    assert vp.mass_kg(-1.0) == vp.dry_mass_kg


@pytest.mark.parametrize(
    ("field", "value"),
    [("dry_mass_kg", 0.0), ("dry_mass_kg", -5.0), ("max_thrust_n", 100.0), ("spray_flow_l_per_min", -1.0),
     ("inertia_dry_kgm2", (2.0, -2.0, 3.0)), ("max_tilt_rad", math.pi), ("motor_time_constant_s", math.nan)],
)
def test_non_physical_values_are_refused(field: str, value: object) -> None:
    with pytest.raises(VehicleParamsError, match=field):
        dataclasses.replace(VehicleParams(), **{field: value})


def test_yaml_round_trip_and_errors(tmp_path: Path) -> None:
    good = tmp_path / "v.yaml"
    good.write_text("vehicle:\n  dry_mass_kg: 22\n  inertia_dry_kgm2: [1.8, 1.9, 3.2]\n", encoding="utf-8")
    vp = load_vehicle(good)
    assert vp.dry_mass_kg == 22.0
    assert vp.inertia_dry_kgm2 == (1.8, 1.9, 3.2)
    assert vp.tank_volume_l == VehicleParams().tank_volume_l
    cases = {
        "unknown.yaml": ("vehicle:\n  wingspan_m: 3\n", "unknown vehicle parameter"),
        "neg.yaml": ("dry_mass_kg: -1\n", "dry_mass_kg"),
        "vec.yaml": ("inertia_dry_kgm2: [1, 2]\n", "inertia_dry_kgm2"),
        "type.yaml": ("dry_mass_kg: heavy\n", "dry_mass_kg"),
        "list.yaml": ("- 1\n- 2\n", "mapping"),
        "bad.yaml": ("vehicle: [unclosed\n", "not valid YAML"),
    }
    for name, (text, match) in cases.items():
        path = tmp_path / name
        path.write_text(text, encoding="utf-8")
        with pytest.raises(VehicleParamsError, match=match) as info:
            load_vehicle(path)
        assert name in str(info.value)
    with pytest.raises(VehicleParamsError, match="cannot read"):
        load_vehicle(tmp_path / "missing.yaml")
    assert vehicle_from_dict({}) == VehicleParams()

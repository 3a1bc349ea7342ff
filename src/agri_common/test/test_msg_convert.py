"""Core <-> message conversions keep every value (ENU/FLU in both)."""

from __future__ import annotations

import numpy as np
import pytest

from agri_common.field import field_from_dict
from agri_common.fleet_clock import FleetClock
from agri_common.msg_convert import (
    command_from_msg,
    command_to_msg,
    duration_to_seconds,
    field_from_msg,
    field_to_msg,
    fleet_hold_from_msg,
    fleet_hold_to_msg,
    seconds_to_duration,
    state_from_msg,
    state_to_msg,
)
from agri_common.types import ControlCommand, DroneStateCore


def test_state_round_trip() -> None:
    s = DroneStateCore(
        position_m=np.array([1.0, 2.0, 3.0]), velocity_mps=np.array([0.1, -0.2, 0.3]),
        attitude_rad=np.array([0.01, -0.02, 1.5]), body_rate_radps=np.array([0.3, 0.2, -0.1]),
        mass_kg=37.5, tank_l=13.5, spraying=True, holding=True,
    )
    msg = state_to_msg(s, drone_id=3, step=12)
    assert (msg.drone_id, msg.step) == (3, 12)
    back = state_from_msg(msg)
    for name in ("position_m", "velocity_mps", "attitude_rad", "body_rate_radps"):
        np.testing.assert_array_equal(getattr(back, name), getattr(s, name))
    assert (back.mass_kg, back.tank_l, back.spraying, back.holding, back.landed) == (37.5, 13.5, True, True, False)


def test_command_round_trip() -> None:
    c = ControlCommand(
        thrust_world_n=np.array([1.0, -2.0, 390.0]), collective_thrust_n=390.1,
        moment_body_nm=np.array([0.5, -0.25, 0.125]), attitude_setpoint_rad=np.array([0.01, 0.02, 0.03]),
        spray=True,
    )
    back = command_from_msg(command_to_msg(c, drone_id=1, step=5))
    np.testing.assert_array_equal(back.thrust_world_n, c.thrust_world_n)
    np.testing.assert_array_equal(back.moment_body_nm, c.moment_body_nm)
    assert back.collective_thrust_n == c.collective_thrust_n
    assert back.spray
    assert not back.hold


def test_duration_conversion() -> None:
    d = seconds_to_duration(12.345678901)
    assert (d.sec, d.nanosec) == (12, 345678901)
    assert duration_to_seconds(d) == 12.345678901


def test_field_round_trip() -> None:
    f = field_from_dict({
        "boundary": [[0, 0], [150, 0], [150, 90], [0, 90]], "keepout_margin_m": 1.5,
        "obstacles": [{"name": "tree", "center": [20, 3], "radius_m": 3.0}],
        "no_spray_zones": [[[100, 10], [110, 10], [110, 20]]],
    })
    back = field_from_msg(field_to_msg(f))
    assert back.area_m2 == f.area_m2
    assert back.obstacles == f.obstacles
    assert back.keepout_margin_m == 1.5
    assert back.no_spray_zones[0].equals(f.no_spray_zones[0])
    assert back.origin is None


def test_fleet_hold_round_trip_moves_the_instants_into_the_consumers_time_base() -> None:
    clock = FleetClock((1_700_000_010.25, 1_700_000_020.0, 1_700_000_030.5), (True, True, False), ramp_s=2.5,
                       reason="drone 1: link lost", rewinds_s=(0.0, 3.5, 0.0))
    msg = fleet_hold_to_msg(clock)
    back = fleet_hold_from_msg(msg, offset_s=-1_700_000_000.0)
    assert back.holds == (True, True, False)
    assert back.rewinds_s == (0.0, 3.5, 0.0)
    assert back.ramp_s == 2.5
    assert back.reason == "drone 1: link lost"
    assert back.instants_s == pytest.approx((10.25, 20.0, 30.5), abs=1e-6)

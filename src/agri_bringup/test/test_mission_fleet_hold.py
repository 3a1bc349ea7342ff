"""mission_node's fleet hold wiring: /drone_<i>/flight_health in, /fleet/hold out."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from agri_bringup.mission_node import MissionNode
from agri_common.msg_convert import fleet_hold_from_msg
from agri_msgs.msg import FlightHealth, MissionStatus
from agri_msgs.srv import ReleaseDrone


def _health(i: int, flying: bool, link: bool = True, lag_s: float = 0.0) -> FlightHealth:
    return FlightHealth(drone_id=i, flying=flying, link_ok=link, rejoin_lag_s=lag_s)


def test_a_drone_off_its_reference_holds_the_fleet_and_a_landed_one_does_not(
    mission_node: Callable[..., MissionNode],
) -> None:
    node = mission_node("n_drones:=2", "fleet_hold:=true", "fleet_hold_ramp_s:=0.2", "fleet_hold_resume_after_s:=0.1")
    sent: list[Any] = []
    node._hold_pub.publish = sent.append  # type: ignore[method-assign]
    node._on_flight_health(0, _health(0, True))
    node._on_flight_health(1, _health(1, True))
    node._check_fleet_hold()
    assert sent == []
    node._on_flight_health(1, _health(1, False, link=False))
    node._check_fleet_hold()
    assert len(sent) == 1
    clock = fleet_hold_from_msg(sent[0])
    assert clock.holding
    assert "drone 1" in clock.reason
    landed = MissionStatus(drone_id=0, phase=MissionStatus.PHASE_LANDED, progress_pct=100.0)
    node._on_status(0, landed)
    assert node.hold is not None
    assert 0 in node.hold.done


def test_without_the_parameter_there_is_no_fleet_hold(mission_node: Callable[..., MissionNode]) -> None:
    node = mission_node("n_drones:=2")
    assert node.hold is None
    node._on_flight_health(0, _health(0, False))
    node._check_fleet_hold()


def test_the_operator_releases_a_lost_drone(mission_node: Callable[..., MissionNode]) -> None:
    node = mission_node("n_drones:=2", "fleet_hold:=true")
    ok = node._on_release(ReleaseDrone.Request(drone_id=1), ReleaseDrone.Response())
    assert ok.success
    assert "released" in ok.message
    assert node.hold is not None
    assert 1 in node.hold.released
    bad = node._on_release(ReleaseDrone.Request(drone_id=5), ReleaseDrone.Response())
    assert not bad.success
    assert "not in the fleet" in bad.message

"""The fleet hold supervisor: who holds the fleet, when it goes on, and the history it publishes."""

from __future__ import annotations

import pytest

from agri_bringup.errors import MissionConfigError
from agri_bringup.fleet_hold import FleetHoldSupervisor, HoldConfig


def _flying(sup: FleetHoldSupervisor, t_s: float, n: int = 3, bad: tuple[int, ...] = ()) -> None:
    for i in range(n):
        sup.on_health(i, i not in bad, t_s)


def test_one_drone_off_its_reference_holds_the_fleet_and_all_back_resumes_it() -> None:
    sup = FleetHoldSupervisor(HoldConfig(3, resume_after_s=2.0))
    _flying(sup, 0.0)
    assert sup.step(0.0) is None
    _flying(sup, 0.5, bad=(1,))
    ev = sup.step(0.5)
    assert ev is not None
    assert ev.hold
    assert ev.drones == (1,)
    assert "drone 1" in ev.message
    assert ev.clock.holding
    assert ev.clock.instants_s == (0.5,)
    assert sup.step(0.6) is None  # no second hold while holding
    _flying(sup, 1.0)
    assert sup.step(1.0) is None
    _flying(sup, 2.0)
    assert sup.step(2.0) is None  # ok for 1 s only
    _flying(sup, 2.5, bad=(2,))
    assert sup.step(2.5) is None  # a new fault restarts the wait
    _flying(sup, 3.0)
    assert sup.step(3.0) is None
    _flying(sup, 4.9)
    assert sup.step(4.9) is None
    _flying(sup, 5.0)
    ev = sup.step(5.0)
    assert ev is not None
    assert not ev.hold
    assert ev.clock.instants_s == (0.5, 5.0)
    assert ev.clock.holds == (True, False)
    assert not sup.holding


def test_a_silent_bridge_holds_the_fleet() -> None:
    sup = FleetHoldSupervisor(HoldConfig(2, stale_s=1.5))
    _flying(sup, 0.0, n=2)
    sup.on_health(0, True, 1.5)
    assert sup.step(1.5) is None
    ev = sup.step(1.6)
    assert ev is not None
    assert ev.hold
    assert ev.drones == (1,)
    assert "no report" in ev.message


def test_drones_not_yet_flying_or_done_do_not_hold_the_fleet() -> None:
    sup = FleetHoldSupervisor(HoldConfig(3))
    sup.on_health(0, True, 0.0)
    sup.on_health(1, False, 0.0)  # still waiting for its start: never flew, not watched
    assert sup.step(0.0) is None
    assert sup.step(10.0) is not None  # drone 0 went quiet: that holds
    sup2 = FleetHoldSupervisor(HoldConfig(2))
    _flying(sup2, 0.0, n=2)
    sup2.mark_done(1)
    sup2.on_health(0, True, 1.0)
    sup2.on_health(1, False, 1.0)  # landed: out of GUIDED
    assert sup2.step(1.0) is None


def test_bad_configuration_is_refused() -> None:
    with pytest.raises(MissionConfigError, match="n_drones"):
        HoldConfig(0)
    with pytest.raises(MissionConfigError, match="resume_after_s"):
        HoldConfig(3, resume_after_s=0.0)

"""The fleet hold supervisor: who holds the fleet, when it goes on, and the history it publishes."""

from __future__ import annotations

import pytest

from agri_bringup.errors import MissionConfigError
from agri_bringup.fleet_hold import FleetHoldSupervisor, HoldConfig
from agri_common.fleet_clock import rewind_duration_s


def _flying(sup: FleetHoldSupervisor, t_s: float, n: int = 3, bad: tuple[int, ...] = ()) -> None:
    for i in range(n):
        sup.on_health(i, i not in bad, t_s)


def test_one_drone_off_its_reference_holds_the_fleet_and_all_back_resumes_it() -> None:
    sup = FleetHoldSupervisor(HoldConfig(3, resume_after_s=2.0, ramp_s=3.0))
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
    for t in (1.0, 2.0, 3.0):  # all back, but the fleet is still slowing down (stopped at 3.5)
        _flying(sup, t)
        assert sup.step(t) is None
    _flying(sup, 3.6, bad=(2,))
    assert sup.step(3.6) is None  # a new fault restarts the wait
    for t in (4.0, 5.0, 5.9):
        _flying(sup, t)
        assert sup.step(t) is None
    _flying(sup, 6.0)
    ev = sup.step(6.0)
    assert ev is not None
    assert not ev.hold
    assert ev.clock.instants_s == (0.5, 6.0)
    assert ev.clock.holds == (True, False)
    assert "after 5.5 s" in ev.message
    assert not sup.holding


def test_a_drone_that_stopped_behind_its_reference_gets_the_fleet_rewound_to_it() -> None:
    sup = FleetHoldSupervisor(HoldConfig(3, resume_after_s=2.0, ramp_s=3.0))
    _flying(sup, 0.0)
    sup.on_health(1, False, 0.2, link_ok=False)  # its radio dropped
    ev = sup.step(0.2)
    assert ev is not None
    assert ev.hold
    for t in (1.0, 2.0, 3.0):
        _flying(sup, t, bad=(1,))
        sup.on_health(1, False, t, link_ok=False)
        assert sup.step(t) is None
    # link back at 4 s: it waits where it stopped, 2.6 reference seconds behind
    _flying(sup, 4.0, bad=(1,))
    sup.on_health(1, False, 4.0, link_ok=True, rejoin_lag_s=2.6)
    ev = sup.step(4.0)
    assert ev is not None
    assert ev.hold
    assert "rewinds 2.6 s" in ev.message
    assert "drone 1" in ev.message
    assert ev.clock.rewinds_s == (0.0, 2.6)
    assert ev.clock.reference_time_s(30.0, 0.0) == pytest.approx(0.2 + 1.5 - 2.6)
    _flying(sup, 5.0)  # the reference came back to it: all fly, but the rewind runs on
    assert sup.step(5.0) is None
    end = ev.clock.instants_s[-1] + rewind_duration_s(2.6, 3.0)
    for t in (end - 0.1, end + 0.5, end + 2.4):  # stopped from ``end``: ok counted from end + 0.5
        _flying(sup, t)
        assert sup.step(t) is None
    _flying(sup, end + 2.5)
    ev = sup.step(end + 2.5)
    assert ev is not None
    assert not ev.hold
    assert ev.clock.holds == (True, True, False)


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


def test_a_released_drone_no_longer_holds_the_fleet() -> None:
    sup = FleetHoldSupervisor(HoldConfig(3, resume_after_s=1.0, ramp_s=1.0))
    _flying(sup, 0.0)
    sup.on_health(2, False, 0.5, link_ok=False)
    assert sup.step(0.5) is not None  # held on drone 2
    for t in (1.0, 2.0, 3.0, 10.0):  # drone 2 never comes back: held for good
        _flying(sup, t, bad=(2,))
        sup.on_health(2, False, t, link_ok=False)
        assert sup.step(t) is None
    assert "released" in sup.release(2)
    for t in (10.5, 11.4):
        _flying(sup, t, n=2)
        assert sup.step(t) is None
    _flying(sup, 11.6, n=2)
    ev = sup.step(11.6)
    assert ev is not None
    assert not ev.hold  # the others go on without it
    with pytest.raises(MissionConfigError, match="not in the fleet"):
        sup.release(7)

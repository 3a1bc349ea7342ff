"""Mission watcher core: progress, completion, dead controllers."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from agri_bringup.errors import MissionConfigError
from agri_bringup.mission_monitor import FleetMonitor, MonitorConfig, Outcome
from agri_common.types import Phase


def _mon(n: int = 3, timeout_s: float = 2.0) -> FleetMonitor:
    return FleetMonitor(MonitorConfig(n, timeout_s))


def test_complete_only_when_every_drone_landed() -> None:
    m = _mon()
    for i in range(3):
        m.on_status(i, int(Phase.SPRAY), 50.0, "", 0.0)
    assert m.report(0.5).outcome is Outcome.RUNNING
    m.on_status(0, int(Phase.LANDED), 100.0, "", 1.0)
    m.on_status(1, int(Phase.LANDED), 100.0, "", 1.0)
    assert m.report(1.1).outcome is Outcome.RUNNING
    m.on_status(2, int(Phase.LANDED), 100.0, "", 1.2)
    rep = m.report(1.3)
    assert rep.outcome is Outcome.COMPLETE
    assert rep.progress_pct == pytest.approx(100.0)


def test_silent_controller_is_dead_once_and_the_others_still_complete() -> None:
    m = _mon(timeout_s=2.0)
    for i in range(3):
        m.on_status(i, int(Phase.SPRAY), 40.0, "", 0.0)
    m.on_status(0, int(Phase.SPRAY), 45.0, "", 1.9)
    m.on_status(1, int(Phase.SPRAY), 45.0, "", 1.9)
    assert m.report(1.95).dead == ()
    rep = m.report(2.5)
    assert rep.newly_dead == (2,)
    assert rep.dead == (2,)
    assert m.report(2.6).newly_dead == (), "a death is reported once"
    m.on_status(0, int(Phase.LANDED), 100.0, "", 3.0)
    m.on_status(1, int(Phase.LANDED), 100.0, "", 3.0)
    assert m.report(3.1).outcome is Outcome.COMPLETE_WITH_LOSSES


def test_dead_controller_heard_again_is_back_once_and_counts_for_completion() -> None:
    m = _mon(n=2, timeout_s=2.0)
    m.on_status(0, int(Phase.TAKEOFF), 1.0, "", 0.0)
    m.on_status(1, int(Phase.TAKEOFF), 1.0, "", 0.0)
    m.on_status(1, int(Phase.TAKEOFF), 2.0, "", 2.4)
    assert m.report(2.5).newly_dead == (0,)
    m.on_status(0, int(Phase.SPRAY), 10.0, "", 3.5)
    rep = m.report(3.6)
    assert rep.dead == ()
    assert rep.newly_back == ((0, pytest.approx(3.5)),), "silent from its last status at 0.0 s to 3.5 s"
    assert m.report(3.7).newly_back == (), "a return is reported once"
    m.on_status(0, int(Phase.LANDED), 100.0, "", 4.0)
    assert m.report(4.1).outcome is Outcome.RUNNING, "drone 1 is live and not landed"
    m.on_status(1, int(Phase.LANDED), 100.0, "", 4.2)
    assert m.report(4.3).outcome is Outcome.COMPLETE, "no losses: the returned drone landed too"


def test_never_heard_drones_are_not_dead_and_block_completion() -> None:
    m = _mon(n=2)
    m.on_status(0, int(Phase.LANDED), 100.0, "", 0.0)
    rep = m.report(100.0)
    assert rep.dead == (0,)  # heard, then silent
    assert rep.outcome is Outcome.RUNNING  # drone 1 was never heard


def test_unknown_drone_or_phase_is_ignored() -> None:
    m = _mon()
    assert not m.on_status(7, int(Phase.SPRAY), 1.0, "", 0.0)
    assert not m.on_status(0, 200, 1.0, "", 0.0)
    assert m.report(0.0).drones[0].phase is None


@given(st.lists(st.floats(0.0, 100.0), min_size=1, max_size=20))
def test_progress_is_the_mean_and_bounded(progress: list[float]) -> None:
    m = _mon(n=len(progress))
    for i, p in enumerate(progress):
        m.on_status(i, int(Phase.SPRAY), p, "", 0.0)
    rep = m.report(0.0)
    assert rep.progress_pct == pytest.approx(sum(progress) / len(progress))
    assert "SPRAYx" in rep.line(12.0)
    assert "sim" in rep.line(12.0)


@pytest.mark.parametrize(("n", "timeout"), [(0, 1.0), (2, 0.0), (2, -1.0)])
def test_bad_config_is_refused(n: int, timeout: float) -> None:
    with pytest.raises(MissionConfigError):
        MonitorConfig(n, timeout)


def test_a_slow_run_is_not_a_dead_controller() -> None:
    """Overloaded: 10 s of wall time but only 1 s of sim time since the last status."""
    m = _mon(n=2, timeout_s=2.0)
    m.on_status(0, int(Phase.SPRAY), 10.0, "", 0.0, sim_s=50.0)
    m.on_status(1, int(Phase.SPRAY), 10.0, "", 0.0, sim_s=50.0)
    assert m.report(10.0, 51.0).dead == ()
    m.on_status(0, int(Phase.SPRAY), 12.0, "", 10.0, sim_s=51.0)
    assert m.report(11.5, 52.6).dead == (1,), "silent in wall and sim time while drone 0 flies on"

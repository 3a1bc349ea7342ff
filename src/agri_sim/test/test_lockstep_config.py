"""The ROS-free command bookkeeping of sim_node and its parameter conversion."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from agri_common.vehicle import VehicleParams
from agri_sim.errors import SimConfigError
from agri_sim.lockstep import CommandRow, LockstepGate, Offer, Pacer, RealtimeWatchdog
from agri_sim.node_config import StateTransport, build_config, parameter_specs


def _row(thrust: float = 300.0, hold: bool = False) -> CommandRow:
    return CommandRow(thrust, 1.0, 2.0, 3.0, True, hold)


def test_gate_waits_for_every_drone_of_step_k() -> None:
    g = LockstepGate(3, drone_timeout_s=0.0)
    g.begin(4, now_s=0.0)
    assert g.offer(0, 4, _row()) is Offer.ACCEPTED
    assert g.offer(0, 4, _row(999.0)) is Offer.DUPLICATE
    assert g.offer(1, 3, _row()) is Offer.STALE
    assert g.offer(1, 5, _row()) is Offer.FUTURE
    assert g.offer(7, 4, _row()) is Offer.UNKNOWN_DRONE
    assert g.offer(1, 4, _row(math.nan)) is Offer.NON_FINITE
    assert g.offer(2, 4, _row(math.inf)) is Offer.NON_FINITE
    assert not g.ready()
    assert g.check_lost(100.0) == []  # disabled
    assert g.offer(1, 4, _row(hold=True)) is Offer.ACCEPTED
    assert g.offer(2, 4, _row(310.0)) is Offer.ACCEPTED
    assert g.ready()
    np.testing.assert_array_equal(g.cmd[0], [300.0, 1.0, 2.0, 3.0, 1.0])
    assert g.cmd[2, 0] == 310.0
    assert g.hold_mask().tolist() == [False, True, False]
    g.begin(5, now_s=1.0)
    assert not g.ready()
    assert g.hold_mask().tolist() == [False, False, False]


def test_gate_declares_a_silent_drone_lost_and_lets_it_rejoin() -> None:
    g = LockstepGate(3, drone_timeout_s=0.5)
    g.begin(0, 0.0)
    assert g.check_lost(10.0) == []  # nobody answered yet: the fleet waits for its plan
    for i in range(3):
        g.offer(i, 0, _row())
    g.begin(1, 20.0)
    assert g.check_lost(25.0) == []  # everybody silent: keep waiting
    g.offer(0, 1, _row())
    g.offer(1, 1, _row())
    assert g.check_lost(20.4) == []  # not yet
    assert g.check_lost(20.6) == [2]
    assert g.check_lost(20.7) == []  # once
    assert g.ready()
    assert g.hold_mask().tolist() == [False, False, True]
    g.begin(2, 21.0)
    g.offer(0, 2, _row())
    g.offer(1, 2, _row())
    assert g.ready()  # a lost drone no longer blocks
    assert g.offer(2, 2, _row()) is Offer.REJOINED
    assert g.hold_mask().tolist() == [False, False, False]
    g.begin(3, 22.0)
    g.offer(0, 3, _row())
    g.offer(1, 3, _row())
    assert not g.ready()  # it rejoined: the sim waits for it again


def test_gate_never_seen_drone_is_not_lost() -> None:
    g = LockstepGate(2, drone_timeout_s=0.5)
    g.begin(0, 0.0)
    g.offer(0, 0, _row())
    assert g.check_lost(5.0) == []
    assert not g.ready()
    with pytest.raises(SimConfigError):
        LockstepGate(2, drone_timeout_s=-1.0)


def test_watchdog_holds_silent_drones_once_and_releases_them() -> None:
    w = RealtimeWatchdog(2, command_timeout_s=0.5, start_s=0.0)
    assert w.update(0.4) == ([], [])
    assert w.hold_mask().tolist() == [True, True]  # no command yet: hold, not free fall
    assert w.offer(0, _row(), 0.45) is Offer.ACCEPTED
    assert w.hold_mask().tolist() == [False, True]
    assert w.update(0.6) == ([1], [])
    assert w.update(0.7) == ([], [])
    assert w.hold_mask().tolist() == [False, True]
    assert w.update(1.0) == ([0], [])
    w.offer(1, _row(), 1.1)
    w.offer(0, _row(hold=True), 1.1)
    assert w.update(1.2) == ([], [0, 1])
    assert w.hold_mask().tolist() == [True, False]  # hold requested by the controller
    assert w.offer(5, _row(), 1.2) is Offer.UNKNOWN_DRONE
    assert w.offer(1, _row(math.nan), 1.2) is Offer.NON_FINITE
    with pytest.raises(SimConfigError):
        RealtimeWatchdog(1, 0.0, 0.0)


def _values(**over: Any) -> dict[str, Any]:
    n = over.get("n_drones", 5)
    vals = {s.name: s.default for s in parameter_specs(VehicleParams(), n)}
    vals.update(over)
    return vals


def test_defaults_build_the_paper_scenario() -> None:
    cfg = build_config(_values())
    assert cfg.n_drones == 5
    assert cfg.lockstep
    assert cfg.state_transport is StateTransport.BOTH
    np.testing.assert_array_equal(cfg.initial_positions_m[:, 0], [3.0, 9.0, 15.0, 21.0, 27.0])
    np.testing.assert_array_equal(cfg.initial_positions_m[:, 1:], [[-10.0, 0.0]] * 5)
    assert cfg.vehicle == VehicleParams()
    assert cfg.disturbance.wind_speed_mps == 3.0
    assert cfg.disturbance.gust_peak_mps == 5.0
    assert cfg.sim.substeps == 10
    assert cfg.command_timeout_s == 0.5
    assert cfg.lockstep_drone_timeout_s == 0.5
    cfg2 = build_config(_values(n_drones=2, initial_positions=[], initial_yaw=[0.1, 0.2], seed=7))
    assert cfg2.initial_positions_m.shape == (2, 3)
    assert cfg2.initial_yaw_rad.tolist() == [0.1, 0.2]
    assert cfg2.disturbance.seed == 7


@pytest.mark.parametrize(
    ("over", "match"),
    [
        ({"vehicle.dry_mass_kg": 0.0}, "dry_mass_kg"),
        ({"vehicle.inertia_dry_kgm2": [2.0, -1.0, 3.0]}, "inertia_dry_kgm2"),
        ({"integration_rate_hz": 0.0}, "integration_rate_hz"),
        ({"control_rate_hz": -100.0}, "control_rate_hz"),
        ({"n_drones": 0}, "n_drones"),
        ({"initial_positions": [0.0, 1.0]}, "initial_positions"),
        ({"initial_positions": [0.0, 0.0, -1.0] * 5}, "below the ground"),
        ({"initial_yaw": [0.0, 1.0]}, "initial_yaw"),
        ({"state_transport": "carrier-pigeon"}, "state_transport"),
        ({"resend_period_s": 0.0}, "resend_period_s"),
        ({"lockstep_drone_timeout_s": -0.1}, "lockstep_drone_timeout_s"),
        ({"seed": -3}, "seed"),
        ({"disturbance.gust_peak_mps": 1.0}, "gust_peak_mps"),
        ({"max_real_time_factor": -1.0}, "max_real_time_factor"),
        ({"max_real_time_factor": 5.0, "lockstep": False}, "lockstep only"),
    ],
)
def test_non_physical_parameters_are_refused(over: dict[str, Any], match: str) -> None:
    with pytest.raises(SimConfigError, match=match):
        build_config(_values(**over))


def test_pacer_without_a_limit_never_waits() -> None:
    p = Pacer(0.0, 0.01)
    for k in range(5):
        p.stepped(1.0)
        assert p.wait_s(1.0 + 1e-9 * k) == 0.0


def test_pacer_spaces_steps_by_step_over_factor() -> None:
    p = Pacer(5.0, 0.01)  # 10 ms of sim per step at 5x: 2 ms of wall per step
    assert p.wait_s(10.0) == 0.0  # the first step goes at once
    p.stepped(10.0)
    assert p.wait_s(10.0) == pytest.approx(0.002)
    assert p.wait_s(10.0015) == pytest.approx(0.0005)
    now = 10.0
    for _ in range(100):  # a loop that sleeps as told runs at exactly the factor
        now += p.wait_s(now)
        p.stepped(now)
    assert now == pytest.approx(10.2)


def test_pacer_after_a_stall_catches_up_by_one_spacing_only() -> None:
    p = Pacer(1.0, 0.01)
    p.stepped(0.0)
    p.stepped(5.0)  # the controllers were silent for 5 s
    assert p.wait_s(5.0) == pytest.approx(0.0)  # one step of catch-up
    p.stepped(5.0)
    assert p.wait_s(5.0) == pytest.approx(0.01)  # then the spacing again: no burst


def test_pacer_refuses_a_negative_factor() -> None:
    with pytest.raises(SimConfigError, match="max_rtf"):
        Pacer(-1.0, 0.01)

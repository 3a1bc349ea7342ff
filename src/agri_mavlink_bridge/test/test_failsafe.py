"""The failsafe state machine: command timeout -> hold, HEARTBEAT loss -> link lost, no stale command."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from agri_common.types import ControlCommand
from agri_mavlink_bridge.failsafe import Failsafe, HoldReason, LinkState


def _cmd(spray: bool = True, hold: bool = False) -> ControlCommand:
    z = np.zeros(3)
    return ControlCommand(thrust_world_n=z, collective_thrust_n=392.0, moment_body_nm=z, attitude_setpoint_rad=z,
                          spray=spray, hold=hold)


def test_no_link_until_heartbeat_and_no_stream_before_first_command() -> None:
    fs = Failsafe(0.5, 1.5)
    assert fs.tick(0.0).state is LinkState.NO_LINK
    fs.on_heartbeat(0.1)
    d = fs.tick(0.2)
    assert d.link_restored
    assert d.state is LinkState.HOLD
    assert d.hold_reason is HoldReason.NO_COMMAND_YET
    assert not d.spray_on


def test_fresh_command_is_active_and_sprays_then_times_out_to_hold() -> None:
    fs = Failsafe(0.5, 1.5)
    fs.on_heartbeat(0.0)
    fs.tick(0.0)
    fs.on_command(_cmd(), 0.0)
    d = fs.tick(0.4)
    assert d.state is LinkState.ACTIVE
    assert d.spray_on
    d = fs.tick(0.51)
    assert d.state is LinkState.HOLD
    assert d.hold_reason is HoldReason.COMMAND_TIMEOUT
    assert d.hold_entered
    assert not d.spray_on
    assert fs.command is None
    assert not fs.tick(0.6).hold_entered  # reported once


def test_hold_flag_of_the_controller_holds() -> None:
    fs = Failsafe(0.5, 1.5)
    fs.on_heartbeat(0.0)
    fs.tick(0.0)
    fs.on_command(_cmd(hold=True), 0.0)
    d = fs.tick(0.1)
    assert d.state is LinkState.HOLD
    assert d.hold_reason is HoldReason.COMMAND_HOLD
    assert not d.spray_on


def test_link_loss_drops_the_command_and_recovery_holds_until_a_fresh_one() -> None:
    fs = Failsafe(0.5, 1.5)
    fs.on_heartbeat(0.0)
    fs.tick(0.0)
    fs.on_command(_cmd(), 1.4)
    assert fs.tick(1.45).state is LinkState.ACTIVE
    d = fs.tick(1.51)
    assert d.link_lost
    assert not d.link_ok
    assert not d.spray_on
    assert fs.command is None
    fs.on_command(_cmd(), 2.0)  # arrives while the link is down: would be stale later
    assert fs.command is None
    fs.on_heartbeat(3.5)
    d = fs.tick(3.5)
    assert d.link_restored
    assert d.state is LinkState.HOLD
    assert d.hold_reason is HoldReason.LINK_RESTORED
    fs.on_command(_cmd(), 3.55)  # the restored tick held even though a command came with the HEARTBEAT
    assert fs.tick(3.55).hold_reason is HoldReason.NONE
    fs.on_command(_cmd(), 3.6)
    assert fs.tick(3.65).state is LinkState.ACTIVE
    assert fs.link_losses == 1


@given(st.lists(st.tuples(st.sampled_from(["hb", "cmd", "tick"]), st.floats(0.0, 0.3)), max_size=60))
def test_spray_is_never_on_without_fresh_heartbeat_and_command(events: list[tuple[str, float]]) -> None:
    fs = Failsafe(0.5, 1.5)
    t = 0.0
    last_hb = last_cmd = -1e9
    for kind, dt in events:
        t += dt
        if kind == "hb":
            fs.on_heartbeat(t)
            last_hb = t
        elif kind == "cmd":
            fs.on_command(_cmd(), t)
            if t - last_hb <= 1.5:
                last_cmd = t
        else:
            d = fs.tick(t)
            if d.spray_on:
                assert t - last_hb <= 1.5
                assert t - last_cmd <= 0.5
            assert d.link_ok == (t - last_hb <= 1.5)

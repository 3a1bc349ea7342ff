"""The automatic start's climb: it waits for the take-off height, and a stalled climb does not hang it."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from agri_common.trajectory import Trajectory
from agri_common.types import Phase
from agri_mavlink_bridge.autostart import CMD_NAV_TAKEOFF, MAV_RESULT_ACCEPTED, AutoStart, Stage
from agri_mavlink_bridge.setpoints import CommandLong


@dataclass
class Snap:
    """The VehicleSnapshot fields the automatic start reads."""

    z_m: float = 0.0
    armed: bool = True
    mode: str = "GUIDED"
    have_position: bool = True
    heartbeat_count: int = 10
    position_m: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def at(self, z_m: float) -> Snap:
        self.position_m = np.array([0.0, 0.0, z_m])
        return self


def _ref() -> Trajectory:
    t = np.arange(0.0, 20.0, 0.1)
    n = t.size
    z = np.minimum(t, 5.0)
    phase = np.where(t < 5.0, int(Phase.TAKEOFF), int(Phase.SPRAY)).astype(np.uint8)
    pos = np.column_stack([np.zeros(n), np.zeros(n), z])
    return Trajectory(t, pos, np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n), np.zeros(n),
                      np.zeros(n, dtype=bool), phase, drone_id=0)


def _climbing(a: AutoStart, ref: Trajectory) -> None:
    snap = Snap().at(0.0)
    a.step(0.0, snap, "GUIDED", ref, {})  # WAIT -> GUIDED -> ARM -> TAKEOFF (sends NAV_TAKEOFF)
    assert a.stage is Stage.TAKEOFF
    a.step(0.1, snap, "GUIDED", ref, {CMD_NAV_TAKEOFF: MAV_RESULT_ACCEPTED})
    assert a.stage is Stage.CLIMB


def test_climb_waits_for_the_height_then_starts_the_reference_clock() -> None:
    ref = _ref()
    a = AutoStart(CommandLong(176, (1.0, 4.0, 0, 0, 0, 0, 0)))
    _climbing(a, ref)
    for k in range(40):  # 1 m/s: not there before 4.7 m
        now = 0.2 + 0.1 * k
        a.step(now, Snap().at(min(0.1 * k, 4.6)), "GUIDED", ref, {})
        assert a.stage is Stage.CLIMB
    a.step(10.0, Snap().at(4.75), "GUIDED", ref, {})
    assert a.stage is Stage.FLYING
    first_after_takeoff_s = float(ref.t_s[np.flatnonzero(ref.phase != int(Phase.TAKEOFF))[0]])
    assert a.flight_start_s == 10.0 - first_after_takeoff_s


def test_a_stalled_climb_flies_the_reference_from_where_it_is() -> None:
    ref = _ref()
    a = AutoStart(CommandLong(176, (1.0, 4.0, 0, 0, 0, 0, 0)), climb_stall_s=5.0)
    _climbing(a, ref)
    for k in range(30):  # climbs to 4.4 m in 3 s, then stops there (a hold target cut the take-off short)
        a.step(0.2 + 0.1 * k, Snap().at(min(0.15 * k, 4.4)), "GUIDED", ref, {})
    t = 3.2
    while a.stage is Stage.CLIMB and t < 20.0:
        t += 0.1
        a.step(t, Snap().at(4.4 + 0.01 * np.sin(t)), "GUIDED", ref, {})  # a little noise is no progress
    assert a.stage is Stage.FLYING
    stalled_since = 0.2 + 0.1 * 29  # ~4.4 m first reached
    assert 5.0 - 0.3 <= t - stalled_since <= 5.0 + 0.3


def test_with_a_fleet_start_every_drone_starts_the_reference_at_it() -> None:
    ref = _ref()
    first_after_takeoff_s = float(ref.t_s[np.flatnonzero(ref.phase != int(Phase.TAKEOFF))[0]])
    early = AutoStart(CommandLong(176, (1.0, 4.0, 0, 0, 0, 0, 0)), wait_for_fleet_start=True)
    late = AutoStart(CommandLong(176, (1.0, 4.0, 0, 0, 0, 0, 0)), wait_for_fleet_start=True)
    for a in (early, late):
        _climbing(a, ref)
    early.step(3.0, Snap().at(5.0), "GUIDED", ref, {})
    assert early.stage is Stage.READY
    assert early.ready
    assert not early.streaming  # hovering at the take-off height: no target yet
    for t in (4.0, 6.0, 8.0):  # the other drone is still climbing: no fleet start, keep hovering
        early.step(t, Snap().at(5.0), "GUIDED", ref, {})
        late.step(t, Snap().at(1.0 + 0.3 * t), "GUIDED", ref, {})
        assert early.stage is Stage.READY
    late.step(9.0, Snap().at(5.0), "GUIDED", ref, {})
    assert late.stage is Stage.READY
    for a in (early, late):  # mission_node: every drone ready -> one start, 2 s on
        a.set_fleet_start(11.0)
    for t in (10.0, 10.9):
        for a in (early, late):
            a.step(t, Snap().at(5.0), "GUIDED", ref, {})
            assert a.stage is Stage.READY
    for a in (early, late):
        a.step(11.0, Snap().at(5.0), "GUIDED", ref, {})
        assert a.stage is Stage.FLYING
        assert a.flight_start_s == 11.0 - first_after_takeoff_s  # one clock for the fleet
    straggler = AutoStart(CommandLong(176, (1.0, 4.0, 0, 0, 0, 0, 0)), wait_for_fleet_start=True)
    _climbing(straggler, ref)
    straggler.set_fleet_start(2.0)  # the fleet left without it
    cmd = straggler.step(30.0, Snap().at(5.0), "GUIDED", ref, {})
    # on its own, late clock it would fly the others' paths behind them: it lands where it is instead
    assert straggler.stage is Stage.MISSED
    assert not straggler.streaming
    assert math.isnan(straggler.flight_start_s)
    assert cmd is not None
    assert cmd.command == 21  # MAV_CMD_NAV_LAND
    assert straggler.step(30.5, Snap().at(5.0), "GUIDED", ref, {}) is None  # retried each retry_s only
    assert straggler.step(31.1, Snap().at(5.0), "GUIDED", ref, {}) is not None
    assert straggler.step(32.5, Snap().at(4.0), "GUIDED", ref, {21: 0}) is None  # ACCEPTED: the autopilot lands
    assert straggler.stage is Stage.MISSED
    on_time = AutoStart(CommandLong(176, (1.0, 4.0, 0, 0, 0, 0, 0)), wait_for_fleet_start=True)
    _climbing(on_time, ref)
    on_time.set_fleet_start(29.6)  # within a tick's jitter of the start: on time
    on_time.step(30.0, Snap().at(5.0), "GUIDED", ref, {})
    assert on_time.stage is Stage.FLYING
    assert on_time.flight_start_s == 29.6 - first_after_takeoff_s


def test_an_operator_flown_vehicle_waits_for_the_fleet_start() -> None:
    """No auto start (a real aircraft): nothing streams until the operator has it armed, guided and at
    the take-off height, and the fleet start has come."""
    from agri_mavlink_bridge.fleet_start import FleetStartGate

    ref = _ref()
    first_after_takeoff_s = float(ref.t_s[np.flatnonzero(ref.phase != int(Phase.TAKEOFF))[0]])
    gate = FleetStartGate()
    gate.step(0.0, Snap(armed=False).at(0.0), "GUIDED", ref)
    gate.set_fleet_start(20.0)
    gate.step(1.0, Snap(mode="LOITER").at(5.0), "GUIDED", ref)  # at height, but not in the guided mode
    assert not gate.ready
    gate.step(2.0, Snap().at(3.0), "GUIDED", ref)  # climbing under the operator's take-off
    assert not gate.ready
    gate.step(3.0, Snap().at(4.8), "GUIDED", ref)
    assert gate.ready
    assert not gate.streaming
    gate.step(19.9, Snap().at(4.5), "GUIDED", ref)  # ready is sticky; the start is not due
    assert not gate.streaming
    gate.step(20.0, Snap().at(4.9), "GUIDED", ref)
    assert gate.streaming
    assert gate.flight_start_s == 20.0 - first_after_takeoff_s


def test_an_operator_flown_vehicle_not_placed_on_the_field_is_never_ready() -> None:
    """Armed, guided and at height, but its EKF origin is not known yet (no position in the field
    frame): not ready, so the fleet start cannot set it flying a plan shifted by its boot position."""
    from agri_mavlink_bridge.fleet_start import FleetStartGate

    ref = _ref()
    gate = FleetStartGate()
    gate.set_fleet_start(10.0)
    for t in (1.0, 5.0, 10.0, 10.2):
        gate.step(t, Snap(have_position=False).at(5.0), "GUIDED", ref)
    assert not gate.ready
    assert not gate.streaming


def test_an_operator_flown_vehicle_that_missed_the_fleet_start_never_streams() -> None:
    """Ready 3 s after the fleet start: it keeps hovering (its operator lands it) instead of flying
    the reference 3 s behind the others on their paths."""
    from agri_mavlink_bridge.fleet_start import FleetStartGate

    ref = _ref()
    gate = FleetStartGate()
    gate.set_fleet_start(10.0)
    gate.step(9.0, Snap().at(2.0), "GUIDED", ref)  # still climbing at the start
    gate.step(13.0, Snap().at(5.0), "GUIDED", ref)
    assert gate.ready
    assert gate.missed
    for t in (13.1, 20.0, 60.0):
        gate.step(t, Snap().at(5.0), "GUIDED", ref)
        assert not gate.streaming
    assert math.isnan(gate.flight_start_s)

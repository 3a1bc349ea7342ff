"""COMMAND_ACKs the bridge acts on, co-simulated on one fake clock against a simulated ArduCopter:

- the spray valve as the vehicle has it: a refused valve command (a spray channel that belongs to a
  function, SERVOn_FUNCTION set, refuses MAV_CMD_DO_SET_SERVO, as ArduPilot does) is spray off;
- a service waiting for its ACK keeps the node's outputs going.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from agri_common.trajectory import Trajectory
from agri_common.types import Phase
from agri_mavlink_bridge.autostart import Stage

pytestmark = pytest.mark.slow


def _spraying_leg(dt_s: float = 0.05) -> Trajectory:
    """Take off to 5 m in 5 s, then 60 m east at 4 m/s with the valve open, then land."""
    t = np.arange(0.0, 5.0 + 15.0 + 10.0 + 1e-9, dt_s)
    n = t.size
    cruise = (t >= 5.0) & (t < 20.0)
    x = 4.0 * np.clip(t - 5.0, 0.0, 15.0)
    z = np.where(t < 5.0, t, np.where(t < 20.0, 5.0, np.maximum(5.0 - 0.5 * (t - 20.0), 0.0)))
    phase = np.where(t < 5.0, int(Phase.TAKEOFF), np.where(cruise, int(Phase.SPRAY), int(Phase.LANDING)))
    vel = np.column_stack([np.where(cruise, 4.0, 0.0), np.zeros(n), np.zeros(n)])
    return Trajectory(t, np.column_stack([x, np.zeros(n), z]), vel, np.zeros((n, 3)), np.zeros(n), np.zeros(n),
                      cruise, phase.astype(np.uint8), drone_id=0)


@pytest.mark.parametrize("channel_function", [0, 16])
def test_a_refused_valve_command_reads_as_spray_off(flight: Callable[..., Any], channel_function: int) -> None:
    f = flight(_spraying_leg())
    co, bridge = f.co, f.bridge
    ap = co.server.autopilots[0]
    ap.config = replace(ap.config, spray_channel_function=channel_function)
    assert bridge.autostart is not None
    while bridge.autostart.stage is not Stage.FLYING and co.t < 60.0:
        co.advance(0.1)
    reported, valve = [], []
    for _ in range(50):  # 5 s into the spraying leg
        co.advance(0.1)
        reported.append(bridge.spraying)
        valve.append(ap.spray_on)
    commanded = [on for _t, on in f.sprays[-50:]]
    assert sum(commanded) > 40  # the controller asks for the valve open all along
    if channel_function:
        assert not any(valve)  # the vehicle kept it shut
        assert not any(reported[5:])  # and the bridge says so, once the first ACK is in
        assert bridge.counters.nacks >= 1
    else:
        assert sum(valve) > 40
        assert sum(reported) > 40


def test_a_service_waiting_for_its_ack_keeps_the_nodes_outputs_going(flight: Callable[..., Any]) -> None:
    """A service call waits up to ack_timeout_s for its COMMAND_ACK; meanwhile every tick's decision goes
    to ``after_tick``, where bridge_node publishes its state and flight health (mission_node takes 1.5 s
    of silence from a bridge as a dead one)."""
    from agri_sim.mavlink_vehicle_server import LinkOutage

    f = flight(_spraying_leg())
    co, bridge = f.co, f.bridge
    assert bridge.autostart is not None
    while bridge.autostart.stage is not Stage.FLYING and co.t < 60.0:
        co.advance(0.1)
    co.advance(1.0)
    co.server.config = replace(co.server.config, link_outages=(
        LinkOutage(0, co.t - co.server.first_setpoint_s(0), 3.0),))  # the ACK never comes
    ticks: list[object] = []
    bridge.after_tick = ticks.append
    t0 = co.t
    result = bridge.land()
    waited_s = co.t - t0
    assert not result.success
    assert "no COMMAND_ACK" in result.message
    assert waited_s == pytest.approx(bridge.config.ack_timeout_s, abs=0.1)
    assert len(ticks) >= 0.9 * waited_s * bridge.config.setpoint_rate_hz

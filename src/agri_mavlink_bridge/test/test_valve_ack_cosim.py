"""The spray valve as the vehicle has it: a refused valve command is spray off, not spray on.

Co-simulation on one fake clock against a simulated ArduCopter whose spray channel belongs to a
function (SERVOn_FUNCTION set), so that it refuses MAV_CMD_DO_SET_SERVO there, as ArduPilot does.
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

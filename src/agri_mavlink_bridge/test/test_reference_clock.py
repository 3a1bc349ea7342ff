"""One reference clock for the bridge and the controller in the MAVLink backends.

A bridge with ``auto_start`` takes off with the autopilot's own NAV_TAKEOFF first and starts
streaming its reference only then; a controller with ``start_from_vehicle`` takes the bridge's
``reference_start`` (here: :attr:`Bridge.reference_start_s` on the same fake clock, as bridge_node
publishes it) and so reports its phase and progress, and opens the spray valve, with the flight,
not ahead of it by the take-off. Co-simulation on one fake clock against a simulated ArduCopter.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from agri_common.trajectory import Trajectory
from agri_common.types import ControlCommand, Phase
from agri_mavlink_bridge.autostart import Stage, takeoff_plan
from agri_mavlink_bridge.bridge import Bridge
from agri_mavlink_bridge.config import BridgeConfig
from agri_sim.mavlink_vehicle_cosim import free_udp_port

pytestmark = pytest.mark.slow


def _mission(home: tuple[float, float, float] = (5.0, -10.0, 0.0), dt_s: float = 0.05) -> Trajectory:
    """Take off to 5 m in 5 s, 16 m east at 2 m/s spraying from 1 s to 6 s of that leg, land at 0.5 m/s."""
    t = np.arange(0.0, 5.0 + 8.0 + 10.0 + 1e-9, dt_s)
    n = t.size
    x, v, z = np.zeros(n), np.zeros(n), np.zeros(n)
    phase = np.full(n, int(Phase.SPRAY), dtype=np.uint8)
    spray = np.zeros(n, dtype=bool)
    for k, tk in enumerate(t):
        if tk < 5.0:
            u = tk / 5.0
            z[k], phase[k] = 5.0 * u * u * (3.0 - 2.0 * u), int(Phase.TAKEOFF)
            continue
        tau = min(tk - 5.0, 8.0)
        x[k], v[k], z[k] = 2.0 * tau, 2.0 if tk - 5.0 < 8.0 else 0.0, 5.0
        spray[k] = 1.0 <= tk - 5.0 < 6.0
        if tk - 5.0 >= 8.0:
            z[k], phase[k] = max(5.0 - 0.5 * (tk - 13.0), 0.0), int(Phase.LANDING)
    pos = np.column_stack([home[0] + x, np.full(n, home[1]), home[2] + z])
    vel = np.column_stack([v, np.zeros(n), np.zeros(n)])
    return Trajectory(t, pos, vel, np.zeros((n, 3)), np.zeros(n), np.zeros(n), spray, phase, drone_id=0)


def test_controller_reference_clock_follows_the_bridge_take_off(flight: Callable[..., Any]) -> None:
    ref = _mission()
    t_first, _height = takeoff_plan(ref)
    f = flight(ref)  # the controller ticks as controller_node does, with bridge_node's reference_start
    co, bridge, runtime = f.co, f.bridge, f.runtime
    assert bridge.autostart is not None
    log: list[tuple[float, Stage, Phase, float, bool, float | None]] = []

    def observe(cmd: ControlCommand, start: float | None) -> None:
        st = runtime.status()
        log.append((co.t, bridge.autostart.stage, st.phase, st.progress_pct, cmd.spray, start))  # type: ignore[union-attr]

    f.observe = observe
    while bridge.autostart.stage is not Stage.DONE and co.t < ref.duration_s + 60.0:
        co.advance(0.1)
    assert bridge.autostart.stage is Stage.DONE
    flight_start = bridge.autostart.flight_start_s
    before = [row for row in log if row[1] not in (Stage.FLYING, Stage.LANDING, Stage.DONE)]
    assert before, "the take-off took some ticks"
    assert all(row[5] is None for row in before)  # the bridge has no start before FLYING
    assert all(row[3] == 0.0 and not row[4] for row in before)  # 0 %, spray closed while the autopilot climbs
    assert {row[2] for row in before} <= {Phase.IDLE, Phase.TAKEOFF}
    assert flight_start + t_first > before[0][0] + 1.0  # the autopilot's take-off took longer than nothing
    flying = [row for row in log if row[1] is Stage.FLYING]
    for t, _stage, _phase, pct, spray, start in flying:
        assert start == flight_start
        tau = t - flight_start
        assert pct == pytest.approx(100.0 * min(tau / ref.duration_s, 1.0))
        assert spray == ref.sample(tau).spray  # the valve opens and closes with the streamed reference
    on = [row[0] - flight_start for row in flying if row[4]]
    assert on, "it sprayed"
    assert min(on) == pytest.approx(t_first + 1.0, abs=0.11)
    assert max(on) == pytest.approx(t_first + 6.0, abs=0.11)
    assert log[-1][2] is Phase.LANDED or log[-1][2] is Phase.LANDING


def test_without_auto_start_the_reference_starts_when_it_comes() -> None:
    now = [12.0]
    bridge = Bridge(BridgeConfig(connection_url=f"udpout:127.0.0.1:{free_udp_port()}"), clock=lambda: now[0])
    try:
        assert bridge.reference_start_s is None
        bridge.on_reference(_mission())
        assert bridge.reference_start_s == 12.0
        bridge.on_reference(_mission(), start_s=3.0)  # a stamped reference: its own t = 0
        assert bridge.reference_start_s == 3.0
    finally:
        bridge.close()

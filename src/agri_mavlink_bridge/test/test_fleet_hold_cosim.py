"""A fleet hold through the bridge and the controller runtime, against a simulated ArduCopter.

One fake clock (co-simulation, as SITL's lock-step). The drone flies its reference east at
4 m/s; the fleet holds (another drone's fault), then its own radio link drops for 3 s, then
the fleet resumes. Asserted: the streamed reference slows to a stop along the path and stays
there (the setpoints freeze), the valve shuts, the aircraft comes to rest at the frozen point;
during its own outage the bridge stops reporting ``flying_reference`` (what mission_node's
supervisor watches) and reports it again once the link is back; after the resume the
reference goes on from where it stopped, not from where the plan's clock had got to.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from agri_common.fleet_clock import FleetClock, rewind_duration_s
from agri_common.trajectory import Trajectory
from agri_common.types import Phase
from agri_mavlink_bridge.autostart import Stage, landing_time_s
from agri_mavlink_bridge.setpoints import PositionTarget
from agri_sim.mavlink_vehicle_server import LinkOutage

pytestmark = pytest.mark.slow
RAMP_S = 3.0


def _east(home: tuple[float, float, float], dt_s: float = 0.05) -> Trajectory:
    """Take off to 5 m in 5 s, then 120 m east at 4 m/s, spraying, then land at 0.5 m/s."""
    t = np.arange(0.0, 5.0 + 30.0 + 10.0 + 1e-9, dt_s)
    n = t.size
    x, v, z = np.zeros(n), np.zeros(n), np.zeros(n)
    phase = np.full(n, int(Phase.SPRAY), dtype=np.uint8)
    for k, tk in enumerate(t):
        if tk < 5.0:
            u = tk / 5.0
            z[k], phase[k] = 5.0 * u * u * (3.0 - 2.0 * u), int(Phase.TAKEOFF)
            continue
        tau = min(tk - 5.0, 30.0)
        x[k], v[k], z[k] = 4.0 * tau, 4.0 if tk - 5.0 < 30.0 else 0.0, 5.0
        if tk - 5.0 >= 30.0:
            z[k], phase[k] = max(5.0 - 0.5 * (tk - 35.0), 0.0), int(Phase.LANDING)
    spray = phase == int(Phase.SPRAY)
    pos = np.column_stack([home[0] + x, np.full(n, home[1]), home[2] + z])
    vel = np.column_stack([v, np.zeros(n), np.zeros(n)])
    return Trajectory(t, pos, vel, np.zeros((n, 3)), np.zeros(n), np.zeros(n), spray, phase, drone_id=0)


def test_the_streamed_reference_stops_and_goes_on_with_the_fleet(flight: Callable[..., Any]) -> None:
    ref = _east((0.0, -10.0, 0.0))
    f = flight(ref)
    co, bridge, runtime = f.co, f.bridge, f.runtime
    assert bridge.autostart is not None

    def setpoint_xy() -> np.ndarray:
        sp = bridge.last_setpoint
        assert isinstance(sp, PositionTarget)
        return np.array(sp.position_ned_m[:2])

    while bridge.autostart.stage is not Stage.FLYING and co.t < 120.0:
        co.advance(0.1)
    assert bridge.autostart.stage is Stage.FLYING
    start = bridge.autostart.flight_start_s
    co.advance(10.0)  # into the spray leg
    assert bridge.flying_reference
    t_hold = co.t
    f.set_fleet_clock(FleetClock((t_hold,), (True,), ramp_s=RAMP_S, reason="drone 3: link lost"))
    co.advance(RAMP_S + 6.0)
    frozen = setpoint_xy()
    co.advance(1.0)
    assert np.allclose(setpoint_xy(), frozen)  # stopped on the path
    tau_frozen = t_hold - start + RAMP_S / 2  # the stop ramp flies half its duration of reference
    assert runtime.status().detail == "fleet hold: drone 3: link lost"
    snap = bridge.snapshot()
    assert np.linalg.norm(snap.velocity_mps[:2]) < 0.3
    want = ref.sample(tau_frozen).position_m
    assert np.linalg.norm(snap.position_m[:2] - want[:2]) < 0.5
    assert not f.sprays[-1][1]  # no dose on one spot
    assert bridge.flying_reference  # this drone is fine: it flies its (stopped) reference

    # its own radio drops for 3 s while the fleet holds
    cut = LinkOutage(0, co.t - co.server.first_setpoint_s(0), 3.0)
    co.server.config = replace(co.server.config, link_outages=(cut,))
    co.advance(0.7)
    assert bridge.flying_reference  # the HEARTBEAT timeout (1.5 s) has not run out yet ...
    assert not bridge.flight_ok  # ... but the missing positions already tell mission_node
    co.advance(1.3)
    assert not bridge.flying_reference  # HEARTBEAT lost
    assert not bridge.flight_ok
    co.advance(2.0)
    assert bridge.flying_reference  # back, streaming the stopped reference again
    assert np.allclose(setpoint_xy(), frozen)

    t_resume = co.t
    f.set_fleet_clock(FleetClock((t_hold, t_resume), (True, False), ramp_s=RAMP_S))
    co.advance(RAMP_S + 2.0)
    tau = (co.t - start) - (t_resume - t_hold)  # the hold's time is lost, whole
    assert runtime.status().progress_pct == pytest.approx(100.0 * tau / ref.duration_s, abs=0.5)
    assert f.sprays[-1][1]
    snap = bridge.snapshot()
    assert snap.velocity_mps[0] == pytest.approx(4.0, abs=0.5)
    assert np.linalg.norm(snap.position_m[:2] - ref.sample(tau).position_m[:2]) < 1.0
    assert bridge.flight_ok
    lost_s = t_resume - t_hold
    while bridge.autostart.stage is Stage.FLYING and co.t < 200.0:
        co.advance(0.1)
    # the landing comes at the reference's LANDING phase on the fleet's clock: late by the hold
    assert co.t - start - lost_s == pytest.approx(landing_time_s(ref), abs=0.15)
    assert bridge.flight_ok  # landing is the end of its reference, not a fault: it holds nobody


def test_a_drone_that_lost_its_link_in_flight_waits_for_the_fleet_to_rewind_to_it(
    flight: Callable[..., Any],
) -> None:
    """Its radio drops at 4 m/s: it stops (GUID_TIMEOUT, then back to its last target) while the fleet's
    reference slows to a stop ~2 s of reference further on. Back, it does not fly there in a straight
    line: it reports its rejoin lag and holds; the fleet's rewind brings the reference back to it; it
    flies it again, and after the resume sprays only beyond what it sprayed before the drop."""
    ref = _east((0.0, -10.0, 0.0))
    f = flight(ref, sprayer_tune=True, at_sample_time=True)  # GUID_TIMEOUT 0.5 s
    co, bridge = f.co, f.bridge
    assert bridge.autostart is not None
    while bridge.autostart.stage is not Stage.FLYING and co.t < 120.0:
        co.advance(0.1)
    start = bridge.autostart.flight_start_s
    co.advance(10.0)
    t_cut = co.t
    co.server.config = replace(co.server.config, link_outages=(
        LinkOutage(0, co.t - co.server.first_setpoint_s(0), 4.0),))
    co.advance(0.6)
    assert not bridge.flight_ok  # told by the missing positions
    t_hold = co.t  # mission_node's hold (another drone's view of this one's fault)
    f.set_fleet_clock(FleetClock((t_hold,), (True,), ramp_s=RAMP_S))
    co.advance(5.0)  # link back at t_cut + 4
    assert bridge.telemetry_fresh
    lag = bridge.rejoin_lag_s()
    tau_stop = t_hold - start + RAMP_S / 2
    assert 1.0 < lag < tau_stop - (t_cut - start) + 1.0  # it stopped near where its link dropped
    p_wait = bridge.snapshot().position_m.copy()
    co.advance(2.0)
    assert not bridge.flight_ok  # holding where it is, not flying to its stopped reference
    assert np.linalg.norm(bridge.snapshot().position_m[:2] - p_wait[:2]) < 0.5
    t_rewind = co.t
    f.set_fleet_clock(FleetClock((t_hold, t_rewind), (True, True), ramp_s=RAMP_S, rewinds_s=(0.0, lag)))
    co.advance(rewind_duration_s(lag, RAMP_S) + 1.0)
    assert bridge.flight_ok  # flying its reference again, where it is
    assert bridge.rejoin_lag_s() == 0.0
    assert np.linalg.norm(bridge.snapshot().position_m[:2] - p_wait[:2]) < 2.5
    t_resume = co.t
    final = FleetClock((t_hold, t_rewind, t_resume), (True, True, False), ramp_s=RAMP_S, rewinds_s=(0.0, lag, 0.0))
    f.set_fleet_clock(final)
    co.advance(RAMP_S + 4.0)
    assert bridge.snapshot().velocity_mps[0] == pytest.approx(4.0, abs=0.5)
    opened = [t for t, on in f.sprays if t > t_resume and on]
    assert opened, "it sprays again after the resume"
    tau_open = final.reference_time_s(opened[0], start)
    # the valve opens again where the vehicle last reported it open (the link drop): no gap, no twice
    assert t_cut - start - 0.3 <= tau_open <= t_cut - start + 1.0

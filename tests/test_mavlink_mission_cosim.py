"""The paper's mission flown through MAVLink: 5 bridges against 5 simulated ArduCopters
(agri_bringup.mavlink_mission; the whole mission: ``./agri bench mavlink-mission``).

Planner (agri_planner.plan_leader) -> formation (agri_formation.fan_out) -> 5
references. Direct simulation: the SMC controller (agri_smc_controller) flies
them on the sim core in lockstep. Through MAVLink: each bridge core streams its
reference as SET_POSITION_TARGET_LOCAL_NED (position, velocity and acceleration at
50 Hz, sampled ahead by the TIMESYNC-measured one-way latency) to its own port of
one VehicleServer (the same sim core; ArduCopter's GUIDED PosVelAccel path: target
moved along its velocity between updates, jerk-limited kinematic shaping, PSC_*
cascade), after a MAVLink arm and NAV_TAKEOFF to the spray altitude. The vehicles
carry ``SPRAYER_TUNE`` (documented ranges; with ArduCopter's defaults the shaping's
5 m/s^3 jerk and the 5 m/s / 2.5 m/s^2 correction limits give 1.3 m here). Both
runs have the same wind, gusts and seed.

Window: the first WINDOW_S of the mission after the take-off (the 27 s transit at
6 m/s, the first pass with drone 0's detour round the tree at 7 m/s / 4 m/s^2, the
turn and the second pass up to and past drones 3 and 4's detours round the water
tower): every kind of motion the mission has, at about half its length, so the test
stays near 30 s. The rest adds the pylon detours and the return; the whole mission is
the benchmark's (its numbers in docs/STATUS.md, #8). It is a co-simulation: one
fake clock drives the vehicle server and the five bridge cores (real MAVLink 2
packets over loopback UDP), so the result does not depend on the machine's load.

The issue asks for a max tracking error (TAKEOFF/LANDING samples excluded, as the
metrics do) through MAVLink within 2x that of the direct run.
"""

from __future__ import annotations

import numpy as np
import pytest

from agri_bringup.mavlink_mission import (
    first_after_takeoff_s,
    fly_direct,
    fly_via_mavlink,
    paper_mission_references,
)

pytestmark = pytest.mark.slow
WINDOW_S = 123.0
RMS_BOUND_M = 0.05
MAX_BOUND_M = 0.2


@pytest.fixture(scope="module")
def flights() -> tuple[list[np.ndarray], list[np.ndarray]]:
    refs = paper_mission_references()
    t_end = first_after_takeoff_s(refs[0]) + WINDOW_S
    return list(fly_direct(refs, t_end).errors_m), list(fly_via_mavlink(refs, t_end).errors_m)


def test_mission_through_mavlink_tracks_the_reference(flights: tuple[list[np.ndarray], list[np.ndarray]]) -> None:
    """Every drone tracks its reference through MAVLink: RMS under RMS_BOUND_M, none astray (MAX_BOUND_M)."""
    _direct_err, mavlink = flights
    rms = [float(np.sqrt(np.mean(e ** 2))) for e in mavlink]
    print(f"via MAVLink: max {[round(float(e.max()), 3) for e in mavlink]} m, RMS {np.round(rms, 3)} m")
    assert all(len(e) > 100 for e in mavlink)
    assert max(rms) < RMS_BOUND_M
    assert max(float(e.max()) for e in mavlink) < MAX_BOUND_M


def test_mission_through_mavlink_within_twice_the_direct_simulation(
        flights: tuple[list[np.ndarray], list[np.ndarray]]) -> None:
    direct, mavlink = flights
    print(f"max tracking error (m): direct SMC {[round(float(e.max()), 3) for e in direct]}, "
          f"via MAVLink {[round(float(e.max()), 3) for e in mavlink]}")
    assert max(float(e.max()) for e in mavlink) <= 2.0 * max(float(e.max()) for e in direct)

"""The paper's mission flown through MAVLink: 5 bridges against 5 simulated ArduCopters.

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
stays near 30 s; the rest is more of the same (the return and landing add nothing
the metrics count but RETURN samples, like TRANSIT). It is a co-simulation: one
fake clock drives the vehicle server and the five bridge cores (real MAVLink 2
packets over loopback UDP), so the result does not depend on the machine's load.

The issue asks for a max tracking error (TAKEOFF/LANDING samples excluded, as the
metrics do) through MAVLink within 2x that of the direct run.
"""

from __future__ import annotations

import socket

import numpy as np
import pytest

from agri_common.trajectory import Trajectory
from agri_common.types import ControlCommand, Phase
from agri_common.vehicle import VehicleParams
from agri_mavlink_bridge.bridge import Bridge
from agri_mavlink_bridge.config import BridgeConfig
from agri_sim.disturbance import DisturbanceConfig
from agri_sim.fleet import FleetSim
from agri_sim.mavlink_vehicle_config import SPRAYER_TUNE, BootTimeline, CopterParams, EndpointConfig
from agri_sim.mavlink_vehicle_cosim import CoSim
from agri_sim.mavlink_vehicle_server import ServerConfig, VehicleServer

pytest.importorskip("agri_smc_controller.bench")
pytest.importorskip("agri_formation.fanout")
pytestmark = pytest.mark.slow
WINDOW_S = 123.0
SEED = 3
RMS_BOUND_M = 0.05
MAX_BOUND_M = 0.2
TUNE = CopterParams(**SPRAYER_TUNE)


def _references() -> list[Trajectory]:
    from agri_smc_controller.bench import mission_references, paper_field

    refs, _source = mission_references(paper_field())
    return refs


def _first_after_takeoff(ref: Trajectory) -> float:
    return float(ref.t_s[np.flatnonzero(ref.phase != int(Phase.TAKEOFF))[0]])


def _errors(times: np.ndarray, pos: np.ndarray, ref: Trajectory, t0: float, t1: float) -> np.ndarray:
    out = []
    for t, p in zip(times, pos, strict=True):
        if not t0 <= t <= t1:
            continue
        r = ref.sample(float(t))
        if r.phase in (Phase.TAKEOFF, Phase.LANDING):
            continue
        out.append(float(np.linalg.norm(p - r.position_m)))
    return np.asarray(out)


def _direct(refs: list[Trajectory], t_end: float) -> list[np.ndarray]:
    from agri_smc_controller.closed_loop import run_closed_loop
    from agri_smc_controller.runtime import ControllerRuntime
    from agri_smc_controller.smc import SmcController

    homes = np.array([r.position_m[0] for r in refs])
    sim = FleetSim(VehicleParams(), DisturbanceConfig(seed=SEED), len(refs), homes,
                   initial_yaw_rad=np.array([r.yaw_rad[0] for r in refs]))
    runtimes = []
    for i, r in enumerate(refs):
        rt = ControllerRuntime(i, SmcController())
        rt.set_reference(r)
        runtimes.append(rt)
    log = run_closed_loop(sim, runtimes, int(t_end * 100) + 1)
    return [_errors(log.t_s, log.position_m[:, i], r, _first_after_takeoff(r), t_end) for i, r in enumerate(refs)]


def _via_mavlink(refs: list[Trajectory], t_end: float) -> list[np.ndarray]:
    n = len(refs)
    ports = []
    for _ in range(n):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(("127.0.0.1", 0))
            ports.append(int(s.getsockname()[1]))
    eps = tuple(EndpointConfig(url=f"udpin:127.0.0.1:{p}", system_id=i + 1, boot=BootTimeline.quick(),
                               params=TUNE) for i, p in enumerate(ports))
    homes = tuple(tuple(float(v) for v in r.position_m[0]) for r in refs)
    server = VehicleServer(ServerConfig(endpoints=eps, homes_enu_m=homes,  # type: ignore[arg-type]
                                        disturbance=DisturbanceConfig(seed=SEED)))
    co = CoSim(server)
    for i, p in enumerate(ports):
        co.add(Bridge(BridgeConfig(connection_url=f"udpout:127.0.0.1:{p}", target_system=i + 1,
                                   setpoint_mode="position", ack_timeout_s=3.0),  # type: ignore[arg-type]
                      clock=co.clock, sleep=co.advance))
    start = [0.0] * n
    log_t: list[float] = []
    log_p: list[np.ndarray] = []
    try:
        co.advance(1.0)
        assert all(b.link_ok for b in co.bridges)
        for b in co.bridges:
            assert b.set_mode("GUIDED").success
        for b in co.bridges:
            end = co.t + 6.0
            while not b.arm().success:
                assert co.t < end
                co.advance(0.3)
        alt = float(refs[0].position_m[np.flatnonzero(refs[0].phase != int(Phase.TAKEOFF))[0], 2])
        for b in co.bridges:
            assert b.takeoff(alt).success
        co.advance(alt / 1.0 + 3.0)
        now = co.t
        for i, (b, r) in enumerate(zip(co.bridges, refs, strict=True)):
            start[i] = now - _first_after_takeoff(r)
            b.on_reference(r, start[i])

            def feed(b: Bridge = b, r: Trajectory = r, t0: float = start[i]) -> None:
                z = np.zeros(3)  # the controller's liveness and spray: here straight from the reference
                b.on_command(ControlCommand(z, 392.0, z, z, spray=r.sample(co.t - t0).spray))

            co.feed[i] = feed
        t_stop = now + (t_end - _first_after_takeoff(refs[0]))
        while co.t < t_stop:
            co.advance(0.01)
            log_t.append(server.sim.t_s)  # the time of the states logged (not the fake clock)
            log_p.append(np.array([s.position_m for s in server.sim.states()]))
        assert all(b.failsafe.link_losses == 0 for b in co.bridges)
        assert all(b.latency.replies > 0 for b in co.bridges)  # the setpoint lead is measured, not assumed
    finally:
        for b in co.bridges:
            b.close()
        server.close()
    t = np.array(log_t)
    p = np.array(log_p)
    return [_errors(t - start[i], p[:, i], r, _first_after_takeoff(r), t_end) for i, r in enumerate(refs)]


@pytest.fixture(scope="module")
def flights() -> tuple[list[np.ndarray], list[np.ndarray]]:
    refs = _references()
    t_end = _first_after_takeoff(refs[0]) + WINDOW_S
    return _direct(refs, t_end), _via_mavlink(refs, t_end)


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

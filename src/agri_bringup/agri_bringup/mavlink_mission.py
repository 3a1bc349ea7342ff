"""The paper's mission flown through MAVLink: 5 bridges against 5 simulated ArduCopters,
against the same references flown directly by the SMC controller on the sim core.

Planner (``agri_planner.plan_leader``) -> formation (``agri_formation.fan_out``) -> one
reference per drone. :func:`fly_direct`: the SMC controller flies them on the sim core
in lockstep (``agri_smc_controller.closed_loop``). :func:`fly_via_mavlink`: each
bridge core streams its reference as SET_POSITION_TARGET_LOCAL_NED (position,
velocity and acceleration at 50 Hz, sampled ahead by the TIMESYNC-measured one-way
latency) to its own port of one ``VehicleServer`` (the same sim core behind
ArduCopter's GUIDED PosVelAccel path: target moved along its velocity between
updates, jerk-limited kinematic shaping, PSC_* cascade), after a MAVLink arm and
NAV_TAKEOFF to the spray altitude. The vehicles carry ``SPRAYER_TUNE`` (documented
ranges in ``agri_sim.mavlink_vehicle_config``). Both flights have the same wind,
gusts and seed.

It is a co-simulation: one fake clock drives the vehicle server and the five bridge
cores (real MAVLink 2 packets over loopback UDP), so the result does not depend on
the machine's load. The tracking error is the distance from each logged state to
the reference at the same time, TAKEOFF and LANDING samples excluded (as the
report's metrics do), from the end of the take-off to ``t_end_s`` of mission time.

Used by ``tests/test_mavlink_mission_cosim.py`` (a window of the
mission, to stay short) and ``./agri bench mavlink-mission`` (the whole mission).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agri_common.trajectory import Trajectory
from agri_common.types import ControlCommand, FloatArray, Phase
from agri_common.vehicle import VehicleParams
from agri_mavlink_bridge.bridge import Bridge
from agri_mavlink_bridge.config import BridgeConfig
from agri_sim.disturbance import DisturbanceConfig
from agri_sim.mavlink_vehicle_config import SPRAYER_TUNE, BootTimeline, CopterParams, EndpointConfig
from agri_sim.mavlink_vehicle_cosim import CoSim, free_udp_port
from agri_sim.mavlink_vehicle_server import ServerConfig, VehicleServer
from agri_sim.mavlink_vehicle_streams import GeoHome

DEFAULT_SEED = 3
"""Disturbance seed of both flights (wind 3 m/s, gusts to 5 m/s: the defaults)."""
HOVER_THRUST_N = 392.0
"""The controller command fed to the bridges' liveness check (its value is not flown)."""


class MissionFlightError(RuntimeError):
    """The MAVLink flight could not be flown (link, mode, arming or take-off refused)."""


@dataclass(frozen=True)
class Flight:
    """Per drone, the tracking error (m) at each logged state and its mission time (s)."""

    errors_m: tuple[FloatArray, ...]
    times_s: tuple[FloatArray, ...]

    def max_m(self) -> list[float]:
        """Max tracking error per drone (m)."""
        return [float(e.max()) for e in self.errors_m]

    def rms_m(self) -> list[float]:
        """RMS tracking error per drone (m)."""
        return [float(np.sqrt(np.mean(e ** 2))) for e in self.errors_m]

    def worst_time_s(self) -> list[float]:
        """Mission time of each drone's max error (s)."""
        return [float(t[int(np.argmax(e))]) for e, t in zip(self.errors_m, self.times_s, strict=True)]


def paper_mission_references() -> list[Trajectory]:
    """The paper simulation field's 5 references: plan_leader + fan_out."""
    from agri_formation.fanout import fan_out
    from agri_planner.planner import plan_leader
    from agri_smc_controller.bench import paper_field

    field = paper_field()
    return list(fan_out(plan_leader(field).trajectory, field).trajectories)


def first_after_takeoff_s(ref: Trajectory) -> float:
    """Mission time of the first sample past the take-off (s)."""
    return float(ref.t_s[np.flatnonzero(ref.phase != int(Phase.TAKEOFF))[0]])


def tracking_errors(times_s: FloatArray, pos_m: FloatArray, ref: Trajectory, t0_s: float,
                    t1_s: float) -> tuple[FloatArray, FloatArray]:
    """|state - reference| at each time in [t0_s, t1_s] outside TAKEOFF/LANDING, and those times."""
    errs: list[float] = []
    kept: list[float] = []
    for t, p in zip(times_s, pos_m, strict=True):
        if not t0_s <= t <= t1_s:
            continue
        r = ref.sample(float(t))
        if r.phase in (Phase.TAKEOFF, Phase.LANDING):
            continue
        errs.append(float(np.linalg.norm(p - r.position_m)))
        kept.append(float(t))
    return np.asarray(errs), np.asarray(kept)


def fly_direct(refs: list[Trajectory], t_end_s: float, seed: int = DEFAULT_SEED) -> Flight:
    """The SMC controller flies ``refs`` on the sim core, in lockstep at 100 Hz, to ``t_end_s``."""
    from agri_smc_controller.closed_loop import fleet_at_references, run_closed_loop
    from agri_smc_controller.smc import SmcController

    sim, runtimes = fleet_at_references(refs, SmcController, VehicleParams(), DisturbanceConfig(seed=seed))
    log = run_closed_loop(sim, runtimes, int(t_end_s * 100) + 1)
    out = [tracking_errors(log.t_s, log.position_m[:, i], r, first_after_takeoff_s(r), t_end_s)
           for i, r in enumerate(refs)]
    return Flight(tuple(e for e, _ in out), tuple(t for _, t in out))


def _free_udp_ports(n: int) -> list[int]:
    ports: list[int] = []
    while len(ports) < n:  # each socket is closed before the next bind: the kernel may hand a port out twice
        port = free_udp_port()
        if port not in ports:
            ports.append(port)
    return ports


def _require(ok: bool, what: str) -> None:
    if not ok:
        raise MissionFlightError(what)


def fly_via_mavlink(refs: list[Trajectory], t_end_s: float, seed: int = DEFAULT_SEED,
                    tune: CopterParams | None = None, ekf_origin_at_home: bool = True) -> Flight:
    """Each bridge core flies its reference through MAVLink against a simulated ArduCopter, to ``t_end_s``.

    ``ekf_origin_at_home`` (default): as real aircraft, each vehicle's local frame starts at its home and its
    bridge places it on the field from GPS_GLOBAL_ORIGIN (:mod:`agri_mavlink_bridge.vehicle_frame`); False: all
    share the field's origin.

    Raises MissionFlightError when a link, mode change, arming or take-off fails, or a link is lost."""
    tune = tune if tune is not None else CopterParams(**SPRAYER_TUNE)
    n = len(refs)
    ports = _free_udp_ports(n)
    eps = tuple(EndpointConfig(url=f"udpin:127.0.0.1:{p}", system_id=i + 1, boot=BootTimeline.quick(),
                               params=tune, ekf_origin_at_home=ekf_origin_at_home) for i, p in enumerate(ports))
    geo = GeoHome()  # the simulator's field origin
    origin = (geo.lat_deg, geo.lon_deg) if ekf_origin_at_home else (math.nan, math.nan)
    homes = tuple(tuple(float(v) for v in r.position_m[0]) for r in refs)
    server = VehicleServer(ServerConfig(endpoints=eps, homes_enu_m=homes,  # type: ignore[arg-type]
                                        disturbance=DisturbanceConfig(seed=seed)))
    co = CoSim(server)
    for i, p in enumerate(ports):
        co.add(Bridge(BridgeConfig(connection_url=f"udpout:127.0.0.1:{p}", target_system=i + 1,
                                   setpoint_mode="position", ack_timeout_s=3.0,  # type: ignore[arg-type]
                                   field_origin_lat_deg=origin[0], field_origin_lon_deg=origin[1]),
                      clock=co.clock, sleep=co.advance))
    start = [0.0] * n
    log_t: list[float] = []
    log_p: list[FloatArray] = []
    try:
        co.advance(1.0)
        _require(all(b.link_ok for b in co.bridges), "a bridge has no link after 1 s")
        for b in co.bridges:
            _require(b.set_mode("GUIDED").success, "GUIDED refused")
        for b in co.bridges:
            end = co.t + 6.0
            while not b.arm().success:  # refused until the simulated EKF is ready
                _require(co.t < end, "arming refused for 6 s")
                co.advance(0.3)
        alt = float(refs[0].position_m[np.flatnonzero(refs[0].phase != int(Phase.TAKEOFF))[0], 2])
        for b in co.bridges:
            _require(b.takeoff(alt).success, "NAV_TAKEOFF refused")
        co.advance(alt / 1.0 + 3.0)
        now = co.t
        for i, (b, r) in enumerate(zip(co.bridges, refs, strict=True)):
            start[i] = now - first_after_takeoff_s(r)
            b.on_reference(r, start[i])

            def feed(b: Bridge = b, r: Trajectory = r, t0: float = start[i]) -> None:
                z = np.zeros(3)  # the controller's liveness and spray: here straight from the reference
                b.on_command(ControlCommand(z, HOVER_THRUST_N, z, z, spray=r.sample(co.t - t0).spray))

            co.feed[i] = feed
        t_stop = now + (t_end_s - first_after_takeoff_s(refs[0]))
        while co.t < t_stop:
            co.advance(0.01)
            log_t.append(server.sim.t_s)  # the time of the states logged (not the fake clock)
            log_p.append(np.array([s.position_m for s in server.sim.states()]))
        _require(all(b.failsafe.link_losses == 0 for b in co.bridges), "a link was lost during the flight")
        _require(all(b.latency.replies > 0 for b in co.bridges), "no TIMESYNC reply: the setpoint lead is unmeasured")
    finally:
        for b in co.bridges:
            b.close()
        server.close()
    times = np.array(log_t)
    pos = np.array(log_p)
    out = [tracking_errors(times - start[i], pos[:, i], r, first_after_takeoff_s(r), t_end_s)
           for i, r in enumerate(refs)]
    return Flight(tuple(e for e, _ in out), tuple(tt for _, tt in out))

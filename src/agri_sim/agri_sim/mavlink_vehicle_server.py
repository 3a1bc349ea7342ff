"""The MAVLink vehicle endpoint: n simulated ArduCopters, one MAVLink 2 port each, one FleetSim.

:class:`VehicleServer` owns the sim core (:class:`agri_sim.fleet.FleetSim`),
one :class:`CopterAutopilot` and one :class:`CopterInnerLoops` per drone, and
one pymavlink connection per drone (``udpin:127.0.0.1:<port>`` by default).
Nothing is opened in the constructor: :meth:`start` opens the ports,
:meth:`service` does everything that is due (read packets, step the sim to the
vehicle clock, run the autopilot clocks, send) and returns how long the caller
may sleep. Vehicle time runs ``speedup`` times the wall clock (SITL --speedup).

With a signing key every port signs what it sends and refuses unsigned or badly
signed packets (pymavlink reports them as BAD_DATA "Invalid signature"; they
are counted in :class:`EndpointCounters` and otherwise ignored).
"""

from __future__ import annotations

import contextlib
import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pymavlink import mavutil

from agri_common.types import ControlCommand
from agri_common.vehicle import VehicleParams
from agri_mavlink_bridge.link import use_mavlink2
from agri_mavlink_bridge.signing import SigningKey, wall_clock_ticks
from agri_sim.disturbance import DisturbanceConfig
from agri_sim.errors import SimConfigError
from agri_sim.fleet import FleetSim, SimConfig
from agri_sim.mavlink_vehicle_autopilot import CopterAutopilot
from agri_sim.mavlink_vehicle_config import EndpointConfig
from agri_sim.mavlink_vehicle_control import CopterInnerLoops, InnerLoopGains, TargetKind
from agri_sim.mavlink_vehicle_streams import GeoHome

LOG = logging.getLogger("agri_sim.mavlink_vehicle")
MAX_CATCH_UP_STEPS = 20
MAX_PACKETS_PER_SERVICE = 200
TIME_EPS_S = 1e-9


@dataclass
class EndpointCounters:
    """What one port received and refused."""

    received: int = 0
    sent: int = 0
    bad_signature: int = 0
    malformed: int = 0
    setpoints: int = 0


@dataclass(frozen=True)
class LinkOutage:
    """A radio dropout of one drone, both ways: nothing it sends arrives, nothing sent to it is heard
    (fault injection for the fleet hold). ``start_s`` counts from the drone's first setpoint (the
    start of its flight on the reference, whenever the take-off and the fleet start took)."""

    drone: int
    start_s: float
    duration_s: float

    def __post_init__(self) -> None:
        if self.drone < 0 or not (math.isfinite(self.start_s) and math.isfinite(self.duration_s)) \
                or self.duration_s <= 0.0:
            raise SimConfigError(f"link outage {self}: needs drone >= 0, a finite start and a duration > 0")

    def active(self, drone: int, since_first_setpoint_s: float) -> bool:
        """The outage cuts ``drone``'s link this long after its first setpoint (NaN before one)."""
        t = since_first_setpoint_s
        return drone == self.drone and self.start_s <= t < self.start_s + self.duration_s

    @classmethod
    def parse(cls, text: str) -> LinkOutage:
        """``DRONE:START_S:DURATION_S``."""
        try:
            d, t0, dur = text.split(":")
            return cls(int(d), float(t0), float(dur))
        except ValueError as exc:
            raise SimConfigError(f"link outage {text!r}: expected DRONE:START_S:DURATION_S ({exc})") from exc


@dataclass(frozen=True)
class ServerConfig:
    """The fleet behind the endpoint: one EndpointConfig and one ENU home per drone."""

    endpoints: tuple[EndpointConfig, ...]
    homes_enu_m: tuple[tuple[float, float, float], ...]
    speedup: float = 1.0
    control_rate_hz: float = 100.0
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    seed: int = 0
    link_outages: tuple[LinkOutage, ...] = ()
    geo_origin: GeoHome = field(default_factory=GeoHome)
    """WGS84 position of the field frame's (0, 0, 0): GLOBAL_POSITION_INT, HOME_POSITION, GPS_GLOBAL_ORIGIN."""

    def __post_init__(self) -> None:
        bad = [o for o in self.link_outages if o.drone >= len(self.endpoints)]
        if bad:
            raise SimConfigError(f"link outages {bad} name drones outside the fleet of {len(self.endpoints)}")
        if not self.endpoints or len(self.endpoints) != len(self.homes_enu_m):
            raise SimConfigError(f"{len(self.endpoints)} endpoints but {len(self.homes_enu_m)} homes")
        if not (math.isfinite(self.speedup) and 0.1 <= self.speedup <= 50.0):
            raise SimConfigError(f"speedup={self.speedup} must be in [0.1, 50]")
        urls = [e.url for e in self.endpoints]
        if len(set(urls)) != len(urls):
            raise SimConfigError(f"two drones share a MAVLink URL: {urls}")


class VehicleServer:
    """See the module doc. All wall times are ``time.monotonic`` seconds."""

    def __init__(self, config: ServerConfig, key: SigningKey | None = None) -> None:
        self.config = config
        self.key = key
        n = len(config.endpoints)
        homes = np.asarray(config.homes_enu_m, dtype=np.float64)
        self.sim = FleetSim(config.vehicle, config.disturbance, n, homes, seed=config.seed,
                            config=SimConfig(control_rate_hz=config.control_rate_hz))
        hover = config.endpoints[0].params.MOT_THST_HOVER
        self.autopilots = [CopterAutopilot(e, homes[i], config.geo_origin) for i, e in enumerate(config.endpoints)]
        self.loops = [CopterInnerLoops(config.vehicle, InnerLoopGains.from_params(e.params), hover_thrust=hover)
                      for e in config.endpoints]
        self._param_generation = [0] * n
        self.counters = [EndpointCounters() for _ in range(n)]
        self._conns: list[Any] = []
        self.on_sent: Callable[[int, Any], None] | None = None
        """Called with (drone index, message) after each send (benchmarks: telemetry latency)."""
        self._start_wall_s = math.nan
        self._lag_s = 0.0
        self._first_setpoint_s = [math.nan] * n
        """Vehicle time of each drone's first setpoint (the link outages count from it)."""

    @property
    def n(self) -> int:
        """Number of drones."""
        return len(self.autopilots)

    def start(self, wall_now_s: float | None = None) -> None:
        """Open every port (raises OSError naming the URL if one cannot be bound)."""
        use_mavlink2()
        for e in self.config.endpoints:
            try:
                conn = mavutil.mavlink_connection(e.url, source_system=e.system_id, source_component=e.component_id,
                                                  dialect="ardupilotmega")
            except OSError as exc:
                self.close()
                raise OSError(f"cannot open vehicle endpoint {e.url}: {exc}") from exc
            if self.key is not None:
                conn.setup_signing(self.key.secret, sign_outgoing=True, allow_unsigned_callback=None,
                                   initial_timestamp=wall_clock_ticks(time.time()), link_id=0)
            self._conns.append(conn)
        self._start_wall_s = time.monotonic() if wall_now_s is None else wall_now_s
        states = self.sim.states()
        for ap, s in zip(self.autopilots, states, strict=True):
            ap.periodic(0.0, s)

    def vehicle_time_s(self, wall_now_s: float) -> float:
        """Vehicle clock (s since start) for a wall time."""
        return (wall_now_s - self._start_wall_s - self._lag_s) * self.config.speedup

    def service(self, wall_now_s: float | None = None) -> float:
        """Do what is due; returns the wall time (s) the caller may sleep."""
        wall = time.monotonic() if wall_now_s is None else wall_now_s
        now = self.vehicle_time_s(wall)
        for i, conn in enumerate(self._conns):
            self._read(i, conn, now)
        dt = self.sim.config.control_dt_s
        steps = 0
        while self.sim.t_s + dt <= now + TIME_EPS_S:  # sim.t_s is k * dt: without the epsilon it lags a step
            if steps == MAX_CATCH_UP_STEPS:  # too slow: let the vehicle clock slip instead of bursting
                self._lag_s += (now - self.sim.t_s) / self.config.speedup
                now = self.sim.t_s
                break
            self._step(dt)
            steps += 1
        states = self.sim.states()
        for i, ap in enumerate(self.autopilots):
            ap.periodic(now, states[i])
            self._flush(i)
        return max(0.0, (self.sim.t_s + dt - now) / self.config.speedup)

    def first_setpoint_s(self, i: int) -> float:
        """Vehicle time of drone ``i``'s first setpoint (NaN before one): the link outages count from it."""
        return self._first_setpoint_s[i]

    def link_cut(self, i: int, t_s: float) -> bool:
        """A configured outage cuts drone ``i``'s link at vehicle time ``t_s``."""
        if not self.config.link_outages:
            return False
        return any(o.active(i, t_s - self._first_setpoint_s[i]) for o in self.config.link_outages)

    def _read(self, i: int, conn: Any, now_s: float) -> None:
        c = self.counters[i]
        cut = self.link_cut(i, now_s)
        for _ in range(MAX_PACKETS_PER_SERVICE):
            try:
                msg = conn.recv_msg()
            except (OSError, ValueError) as exc:
                c.malformed += 1
                LOG.warning("drone %d: receive error: %s", i, exc)
                return
            if msg is None:
                return
            if cut:  # lost on the air
                continue
            if msg.get_type() == "BAD_DATA":
                if "signature" in str(getattr(msg, "reason", "")).lower():
                    c.bad_signature += 1
                else:
                    c.malformed += 1
                continue
            c.received += 1
            if msg.get_type() in ("SET_POSITION_TARGET_LOCAL_NED", "SET_ATTITUDE_TARGET"):
                c.setpoints += 1
                if math.isnan(self._first_setpoint_s[i]):
                    self._first_setpoint_s[i] = now_s
            self.autopilots[i].handle(msg, now_s)
            self._flush(i)

    def _step(self, dt_s: float) -> None:
        states = self.sim.states()
        t = self.sim.t_s
        commands: list[ControlCommand | None] = []
        for i, ap in enumerate(self.autopilots):
            if ap.param_generation != self._param_generation[i]:  # a PARAM_SET: the loops take the new gains
                self._param_generation[i] = ap.param_generation
                self.loops[i].set_gains(InnerLoopGains.from_params(ap.copter_params()))
            target = ap.target(t)
            cmd = self.loops[i].update(t, states[i], target, dt_s)
            spray = ap.spray_on and ap.armed and target.kind is not TargetKind.IDLE
            commands.append(ControlCommand(cmd.thrust_world_n, cmd.collective_thrust_n, cmd.moment_body_nm,
                                           cmd.attitude_setpoint_rad, spray=spray))
        self.sim.step(commands)

    def _flush(self, i: int) -> None:
        ap = self.autopilots[i]
        if not ap.outbox:
            return
        if self.link_cut(i, self.sim.t_s):
            ap.outbox.clear()  # lost on the air
            return
        conn = self._conns[i]
        for msg in ap.outbox:
            try:
                conn.mav.send(msg)
                self.counters[i].sent += 1
                if self.on_sent is not None:
                    self.on_sent(i, msg)
            except OSError as exc:  # no peer yet (udpin before the first packet) or a closed peer
                LOG.debug("drone %d: send failed: %s", i, exc)
        ap.outbox.clear()

    def run_for(self, wall_s: float) -> None:
        """Serve for ``wall_s`` seconds (tests and tools without ROS)."""
        end = time.monotonic() + wall_s
        while (now := time.monotonic()) < end:
            time.sleep(min(self.service(now), 0.002, max(end - now, 0.0)))

    def close(self) -> None:
        """Close every port."""
        for conn in self._conns:
            with contextlib.suppress(OSError):
                conn.close()
        self._conns = []

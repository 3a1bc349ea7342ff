"""Co-simulation of a :class:`VehicleServer` and bridge cores on one fake clock (tests, offline runs).

Deterministic and load-independent, as SITL's lock-step: the fake clock advances in 10 ms steps;
at each step the vehicle server is serviced first (reads what the bridges sent, steps the sim,
sends telemetry), then every bridge polls and, when its setpoint period is due, ticks. Loopback
UDP delivers a datagram into the receiver's queue during ``sendto``, so servicing the server and
then polling the bridges at the same fake instant passes every message: the uplink takes one step
(10 ms), the downlink none.
"""

from __future__ import annotations

from collections.abc import Callable

from agri_mavlink_bridge.bridge import Bridge
from agri_mavlink_bridge.config import BridgeConfig
from agri_sim.mavlink_vehicle_server import VehicleServer

STEP_S = 0.01


class CoSim:
    """One fake clock for the vehicle server and the bridges (pass ``clock``/``advance`` to each Bridge)."""

    def __init__(self, server: VehicleServer) -> None:
        self.server = server
        self.t = 0.0
        self.bridges: list[Bridge] = []
        self.next_tick: list[float] = []
        self.feed: list[Callable[[], None] | None] = []
        """Per bridge, called before each of its ticks (a controller's command, say)."""
        server.start(0.0)

    def clock(self) -> float:
        """The fake monotonic clock (s)."""
        return self.t

    def add(self, b: Bridge) -> None:
        """Drive ``b`` (built with ``clock=self.clock, sleep=self.advance``)."""
        self.bridges.append(b)
        self.next_tick.append(0.0)
        self.feed.append(None)

    def advance(self, dt_s: float) -> None:
        """Move the clock by ``dt_s`` in STEP_S steps: vehicle first, then every bridge."""
        end = self.t + dt_s
        while self.t < end - 1e-12:
            self.t = min(self.t + STEP_S, end)
            self.server.service(self.t)
            for i, b in enumerate(self.bridges):
                b.poll()
                if self.t >= self.next_tick[i]:
                    f = self.feed[i]
                    if f is not None:
                        f()
                    b.tick()
                    self.next_tick[i] += b.config.setpoint_period_s

    def close(self) -> None:
        """Close every bridge and the server."""
        for b in self.bridges:
            b.close()
        self.server.close()


def free_udp_port() -> int:
    """A free loopback UDP port (for one co-simulated endpoint)."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def one_vehicle(home_enu_m: tuple[float, float, float],
                bridge_config: BridgeConfig | None = None, sprayer_tune: bool = False,
                ekf_origin_at_home: bool = False) -> tuple[CoSim, Bridge]:
    """A co-simulation of one quick-booting ArduCopter in calm air at ``home_enu_m`` and one bridge to it
    (``bridge_config``'s URL is replaced by the endpoint's; default: ``auto_start``). Fault injection:
    replace ``co.server.config`` with one that has ``link_outages`` (their start counts from the drone's
    first setpoint, ``co.server.first_setpoint_s``). ``sprayer_tune``: the vehicle flies
    :data:`agri_sim.mavlink_vehicle_config.SPRAYER_TUNE` (else ArduCopter's defaults). ``ekf_origin_at_home``: its
    local frame starts at its home, as a real vehicle's (see ``EndpointConfig``)."""
    from dataclasses import replace

    from agri_sim.disturbance import DisturbanceConfig
    from agri_sim.mavlink_vehicle_config import SPRAYER_TUNE, BootTimeline, CopterParams, EndpointConfig
    from agri_sim.mavlink_vehicle_server import ServerConfig

    port = free_udp_port()
    params = CopterParams(**SPRAYER_TUNE) if sprayer_tune else CopterParams()
    server = VehicleServer(ServerConfig(endpoints=(EndpointConfig(url=f"udpin:127.0.0.1:{port}",
                                                                  boot=BootTimeline.quick(), params=params,
                                                                  ekf_origin_at_home=ekf_origin_at_home),),
                                        homes_enu_m=(home_enu_m,), disturbance=DisturbanceConfig.calm()))
    co = CoSim(server)
    url = f"udpout:127.0.0.1:{port}"
    config = BridgeConfig(connection_url=url, auto_start=True) if bridge_config is None else replace(
        bridge_config, connection_url=url)
    bridge = Bridge(config, clock=co.clock, sleep=co.advance)
    co.add(bridge)
    return co, bridge

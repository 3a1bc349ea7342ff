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

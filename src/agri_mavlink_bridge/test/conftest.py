"""Fixtures of the bridge tests: a bridge and a controller runtime flown against a simulated ArduCopter."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np
import pytest

from agri_common.fleet_clock import FleetClock
from agri_common.trajectory import Trajectory
from agri_common.types import ControlCommand
from agri_mavlink_bridge.bridge import Bridge
from agri_sim.mavlink_vehicle_cosim import CoSim, one_vehicle
from agri_smc_controller.runtime import ControllerRuntime, RuntimeConfig


class HoverStandIn:
    """Stand-in controller: the bridge streams position targets; the command carries spray and freshness."""

    def update(self, t_s: float, state: object, reference: object) -> ControlCommand:
        z = np.zeros(3)
        return ControlCommand(z, 392.0, z, z, spray=bool(getattr(reference, "spray", False)))

    def reset(self) -> None:
        pass


@dataclass
class Flight:
    """One co-simulated drone: vehicle, bridge and controller runtime on one fake clock."""

    co: CoSim
    bridge: Bridge
    runtime: ControllerRuntime
    sprays: list[tuple[float, bool]] = field(default_factory=list)
    """(fake time, commanded spray) of every controller tick."""
    observe: Callable[[ControlCommand, float | None], None] | None = None
    """Called after every controller tick with its command and the bridge's reference start."""

    def set_fleet_clock(self, clock: FleetClock) -> None:
        """What bridge_node and controller_node do with a /fleet/hold (one time base here)."""
        self.bridge.on_fleet_hold(clock)
        self.runtime.set_fleet_clock(clock)


@pytest.fixture
def flight() -> Iterator[Callable[..., Flight]]:
    """flight(reference, sprayer_tune=False, at_sample_time=False): a drone with ``auto_start`` at the
    reference's first position, its controller ticking before every bridge tick (as controller_node
    with the bridge's ``reference_start``); ``at_sample_time``: the controller computes at the state's
    sample time, as controller_node does at the state's stamp. Closed after the test."""
    made: list[CoSim] = []

    def make(ref: Trajectory, sprayer_tune: bool = False, at_sample_time: bool = False) -> Flight:
        home = tuple(float(v) for v in ref.position_m[0])
        co, bridge = one_vehicle(home, sprayer_tune=sprayer_tune)  # type: ignore[arg-type]
        made.append(co)
        runtime = ControllerRuntime(0, HoverStandIn(), RuntimeConfig(lockstep=False, start_from_vehicle=True))  # type: ignore[arg-type]
        f = Flight(co, bridge, runtime)

        def control() -> None:
            start = bridge.reference_start_s
            if start is not None and runtime.start_time_s != start:
                runtime.set_start(start)
            t = bridge.position_sample_time_s() if at_sample_time else co.t
            cmd = runtime.compute(t, bridge.state())
            bridge.on_command(cmd)
            f.sprays.append((co.t, cmd.spray))
            if f.observe is not None:
                f.observe(cmd, start)

        bridge.on_reference(ref)
        runtime.set_reference(ref)
        co.feed[0] = control
        return f

    try:
        yield make
    finally:
        for co in made:
            co.close()

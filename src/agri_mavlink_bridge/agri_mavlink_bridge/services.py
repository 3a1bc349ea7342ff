"""The bridge's services (arm, disarm, set mode, take off, land, return): a COMMAND_LONG each, then
polling and ticking until its COMMAND_ACK or the timeout. A mixin of :class:`agri_mavlink_bridge.bridge.Bridge`."""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from agri_mavlink_bridge.config import Autopilot, BridgeConfig
from agri_mavlink_bridge.errors import BridgeConfigError
from agri_mavlink_bridge.modes import set_mode_params
from agri_mavlink_bridge.setpoints import CommandLong

if TYPE_CHECKING:
    from agri_mavlink_bridge.link import MavLink

LOG = logging.getLogger("agri_mavlink_bridge.bridge")
MAV_RESULT_ACCEPTED = 0
MAV_RESULT_NAMES = {0: "ACCEPTED", 1: "TEMPORARILY_REJECTED", 2: "DENIED", 3: "UNSUPPORTED", 4: "FAILED",
                    5: "IN_PROGRESS", 6: "CANCELLED"}
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_DO_SET_MODE = 176


@dataclass(frozen=True)
class CommandResult:
    """Outcome of a service call: success, and a message that says why not."""

    success: bool
    message: str
    result: int = -1


class BridgeServices:
    """Service calls over the bridge's link; the bridge provides the attributes declared here."""

    config: BridgeConfig
    link: MavLink
    counters: Any
    clock: Callable[[], float]
    sleep: Callable[[float], None]
    _acks: dict[int, int]
    after_tick: Callable[[Any], None] | None
    """Called with each tick's decision while a service waits (``poll_until``): bridge_node publishes its
    state and flight health there, so that a 1.5 s wait for an ACK does not read as a dead bridge."""

    @property
    def link_ok(self) -> bool:
        raise NotImplementedError

    def poll(self) -> int:
        raise NotImplementedError

    def tick(self) -> Any:
        raise NotImplementedError

    def poll_until(self, done: Callable[[], bool], timeout_s: float) -> bool:
        """Poll (and tick at the setpoint rate) until ``done()`` after a poll, or ``timeout_s``; whether it was."""
        deadline = self.clock() + timeout_s
        next_tick = self.clock() + self.config.setpoint_period_s
        while self.clock() < deadline:
            self.poll()
            if done():
                return True
            if self.clock() >= next_tick:
                d = self.tick()
                if self.after_tick is not None:
                    self.after_tick(d)  # the node's own outputs (state, health) go on during the wait
                next_tick += self.config.setpoint_period_s
            self.sleep(0.002)
        return False

    def command(self, cmd: CommandLong, what: str, timeout_s: float | None = None) -> CommandResult:
        """Send a COMMAND_LONG and wait for its COMMAND_ACK (polling and ticking meanwhile)."""
        timeout = self.config.ack_timeout_s if timeout_s is None else timeout_s
        if not self.link_ok:
            return CommandResult(False, f"{what}: no link to the vehicle ({self.config.connection_url})")
        self._acks.pop(cmd.command, None)
        self.link.send_command(cmd)
        if self.poll_until(lambda: cmd.command in self._acks, timeout):
            result = self._acks.pop(cmd.command)
            if result == MAV_RESULT_ACCEPTED:
                return CommandResult(True, f"{what}: accepted", result)
            self.counters.nacks += 1
            name = MAV_RESULT_NAMES.get(result, str(result))
            LOG.warning("%s refused by the vehicle: %s", what, name)
            return CommandResult(False, f"{what}: refused by the vehicle ({name})", result)
        self.counters.ack_timeouts += 1
        LOG.warning("%s: no COMMAND_ACK within %.1f s", what, timeout)
        return CommandResult(False, f"{what}: no COMMAND_ACK within {timeout:.1f} s")

    def arm(self) -> CommandResult:
        """MAV_CMD_COMPONENT_ARM_DISARM param1 = 1."""
        return self.command(CommandLong(MAV_CMD_COMPONENT_ARM_DISARM, (1.0, 0, 0, 0, 0, 0, 0)), "arm")

    def disarm(self) -> CommandResult:
        """MAV_CMD_COMPONENT_ARM_DISARM param1 = 0."""
        return self.command(CommandLong(MAV_CMD_COMPONENT_ARM_DISARM, (0.0, 0, 0, 0, 0, 0, 0)), "disarm")

    def set_mode(self, name: str) -> CommandResult:
        """MAV_CMD_DO_SET_MODE with the custom mode of ``name`` (ArduPilot or PX4 numbering)."""
        try:
            p1, p2, p3 = set_mode_params(self.config.autopilot, name)
        except BridgeConfigError as exc:
            return CommandResult(False, f"set_mode: {exc}")
        return self.command(CommandLong(MAV_CMD_DO_SET_MODE, (p1, p2, p3, 0, 0, 0, 0)), f"set_mode {name}")

    def takeoff(self, altitude_m: float) -> CommandResult:
        """MAV_CMD_NAV_TAKEOFF to ``altitude_m`` above home (ArduPilot: param7 relative altitude)."""
        if not (math.isfinite(altitude_m) and 0.5 <= altitude_m <= 120.0):
            return CommandResult(False, f"takeoff: altitude {altitude_m} m outside 0.5..120 m")
        # PX4 takes NaN for "current" yaw/lat/lon; ArduPilot ignores params 1-6.
        unset = math.nan if self.config.autopilot is Autopilot.PX4 else 0.0
        params = (0.0, 0.0, 0.0, unset, unset, unset, float(altitude_m))
        return self.command(CommandLong(MAV_CMD_NAV_TAKEOFF, params), f"takeoff to {altitude_m:.1f} m")

    def land(self) -> CommandResult:
        """MAV_CMD_NAV_LAND at the current position."""
        return self.command(CommandLong(MAV_CMD_NAV_LAND, (0.0, 0, 0, 0, 0, 0, 0)), "land")

    def return_to_launch(self) -> CommandResult:
        """MAV_CMD_NAV_RETURN_TO_LAUNCH."""
        return self.command(CommandLong(MAV_CMD_NAV_RETURN_TO_LAUNCH, (0.0, 0, 0, 0, 0, 0, 0)), "return")

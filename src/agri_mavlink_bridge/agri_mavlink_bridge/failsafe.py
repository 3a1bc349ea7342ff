"""The bridge's failsafe state machine (pure: times in, decisions out).

States, checked in this order on every setpoint tick:

1. ``NO_LINK``: no HEARTBEAT yet, or none for more than ``heartbeat_timeout_s``
   (1.5 s). The spray is reported off, every command held so far is dropped
   (it will be stale when the link returns) and commands arriving meanwhile are
   ignored. The bridge keeps sending, best effort, a hold at the last known
   position and spray off: a link that is only down one way still gets them.
2. ``HOLD``: link up but no command for more than ``command_timeout_s``
   (0.5 s) (a link loss drops the command, so this holds after every
   reconnection until a fresh command arrives), a command asked for a hold, or
   (position mode) no reference: stream a zero-velocity position target at the
   position where the hold began, spray off. Before the very first command
   (``NO_COMMAND_YET``) the spray is off but nothing is streamed: there is no
   flight of ours to hold, and the vehicle's own take-off must not be overridden.
   The tick on which the link comes back is always a hold (``LINK_RESTORED``)
   once a command was ever received.
3. ``ACTIVE``: stream the setpoint derived from the latest command/reference.

The machine also reports edges (link lost, link restored, hold entered) so the
bridge can log once and re-sync mode and arm state on reconnection.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from agri_common.types import ControlCommand


class LinkState(Enum):
    """What the bridge is doing with the setpoint stream."""

    NO_LINK = "no_link"
    HOLD = "hold"
    ACTIVE = "active"


class HoldReason(Enum):
    """Why the stream is a hold."""

    NONE = "none"
    NO_COMMAND_YET = "no command since the link came up"
    COMMAND_TIMEOUT = "no command for more than the command timeout"
    COMMAND_HOLD = "the controller asked for a hold"
    NO_REFERENCE = "no reference trajectory"
    LINK_RESTORED = "the link just came back"


@dataclass(frozen=True)
class FailsafeDecision:
    """Outcome of one tick."""

    state: LinkState
    hold_reason: HoldReason
    spray_on: bool
    link_lost: bool = False
    link_restored: bool = False
    hold_entered: bool = False

    @property
    def link_ok(self) -> bool:
        """HEARTBEAT fresh."""
        return self.state is not LinkState.NO_LINK


class Failsafe:
    """Tracks HEARTBEAT and command freshness; ``tick`` decides what to stream."""

    def __init__(self, command_timeout_s: float, heartbeat_timeout_s: float) -> None:
        self.command_timeout_s = command_timeout_s
        self.heartbeat_timeout_s = heartbeat_timeout_s
        self._last_heartbeat_s = -math.inf
        self._last_command_s = -math.inf
        self._command: ControlCommand | None = None
        self._state = LinkState.NO_LINK
        self._ever_commanded = False
        self.link_losses = 0
        self.holds = 0

    @property
    def command(self) -> ControlCommand | None:
        """The fresh command (None once dropped as stale)."""
        return self._command

    @property
    def state(self) -> LinkState:
        """State after the last tick."""
        return self._state

    def on_heartbeat(self, now_s: float) -> None:
        """A HEARTBEAT of the target vehicle arrived."""
        self._last_heartbeat_s = now_s

    def on_command(self, cmd: ControlCommand, now_s: float) -> None:
        """A command arrived (ignored while the link is down: it could only go stale)."""
        if self._state is LinkState.NO_LINK and not self.heartbeat_fresh(now_s):
            return
        self._command = cmd
        self._last_command_s = now_s
        self._ever_commanded = True

    def heartbeat_fresh(self, now_s: float) -> bool:
        """HEARTBEAT seen within the timeout."""
        return now_s - self._last_heartbeat_s <= self.heartbeat_timeout_s

    def link_down_for_s(self, now_s: float) -> float:
        """Time since the last HEARTBEAT (inf before the first)."""
        return now_s - self._last_heartbeat_s

    def tick(self, now_s: float, have_reference: bool = True) -> FailsafeDecision:
        """Decide the stream for this tick and advance the state."""
        previous = self._state
        if not self.heartbeat_fresh(now_s):
            self._command = None
            self._last_command_s = -math.inf
            self._state = LinkState.NO_LINK
            lost = previous is not LinkState.NO_LINK
            self.link_losses += int(lost)
            return FailsafeDecision(LinkState.NO_LINK, HoldReason.NONE, spray_on=False, link_lost=lost)
        restored = previous is LinkState.NO_LINK
        reason = HoldReason.NONE
        if restored and self._ever_commanded:
            reason = HoldReason.LINK_RESTORED
        elif self._command is None:
            reason = HoldReason.COMMAND_TIMEOUT if self._ever_commanded else HoldReason.NO_COMMAND_YET
        elif now_s - self._last_command_s > self.command_timeout_s:
            reason = HoldReason.COMMAND_TIMEOUT
            self._command = None
        elif self._command.hold:
            reason = HoldReason.COMMAND_HOLD
        elif not have_reference:
            reason = HoldReason.NO_REFERENCE
        if reason is HoldReason.NONE:
            self._state = LinkState.ACTIVE
            cmd = self._command
            return FailsafeDecision(LinkState.ACTIVE, reason, spray_on=bool(cmd and cmd.spray),
                                    link_restored=restored)
        entered = previous is not LinkState.HOLD
        self.holds += int(entered)
        self._state = LinkState.HOLD
        return FailsafeDecision(LinkState.HOLD, reason, spray_on=False, link_restored=restored,
                                hold_entered=entered)

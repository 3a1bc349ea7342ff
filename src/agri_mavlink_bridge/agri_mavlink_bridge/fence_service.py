"""The bridge's fence upload over its link (a mixin of :class:`agri_mavlink_bridge.bridge.Bridge`).

:meth:`BridgeFence.start_fence_upload` sends MISSION_COUNT and returns; the bridge's ``poll`` hands the
vehicle's MISSION_REQUEST(_INT) and MISSION_ACK to :meth:`BridgeFence._on_mission`, and its ``tick`` restarts
a silent upload. :meth:`BridgeFence.upload_fence` does the same and waits, then enables the fence
(ArduPilot: MAV_CMD_DO_FENCE_ENABLE; PX4 enforces an uploaded fence by its GF_ACTION parameter).

On ArduPilot the vehicle holds its fence only once its COMMAND_ACK to DO_FENCE_ENABLE says ACCEPTED:
an upload the vehicle took but whose enable it refused or never answered is not a fence. The enable
is sent again every ``ack_timeout_s`` without an answer, and every :data:`FENCE_RETRY_S` after a refusal.
"""

from __future__ import annotations

import logging
from typing import Any

from agri_mavlink_bridge.config import Autopilot
from agri_mavlink_bridge.fence import FenceItem
from agri_mavlink_bridge.fence_upload import FenceUpload, UploadState
from agri_mavlink_bridge.services import MAV_RESULT_ACCEPTED, MAV_RESULT_NAMES, BridgeServices, CommandResult
from agri_mavlink_bridge.setpoints import CommandLong

LOG = logging.getLogger("agri_mavlink_bridge.bridge")
MAV_CMD_DO_FENCE_ENABLE = 207
FENCE_RETRY_S = 5.0
"""A failed upload of the wanted fence is started again this long after it failed (s)."""


class BridgeFence(BridgeServices):
    """Fence upload; the bridge provides the attributes declared here and in :class:`BridgeServices`."""

    fence_upload: FenceUpload | None
    _fence_wanted: tuple[FenceItem, ...] | None
    _fence_retry_s: float
    _fence_enabled: bool
    _fence_enable_due_s: float
    """When to send DO_FENCE_ENABLE (again) for the uploaded fence (inf: not wanted now)."""

    def set_fence(self, items: tuple[FenceItem, ...] | None) -> None:
        """The fence the vehicle should hold (for the current reference): uploaded by ``tick`` whenever the link
        is up and it is not yet on the vehicle, again after a failure (every :data:`FENCE_RETRY_S`). None: no
        fence is wanted (with ``require_fence`` nothing then flies: a reference without its fence)."""
        if items != self._fence_wanted:
            self._fence_wanted, self._fence_retry_s = items, -float("inf")

    @property
    def fence_ready(self) -> bool:
        """A fence is wanted and is on the vehicle."""
        if self._fence_wanted is None:
            return False
        up = self.fence_upload
        done = up is not None and up.items == self._fence_wanted and up.state is UploadState.DONE
        return done and (self.config.autopilot is Autopilot.PX4 or self._fence_enabled)

    def start_fence_upload(self, items: tuple[FenceItem, ...]) -> None:
        """Begin uploading a fence (replacing any upload in progress); :attr:`fence_upload` tells how it goes."""
        self.fence_upload = FenceUpload(items, step_timeout_s=self.config.ack_timeout_s)
        self._fence_enabled, self._fence_enable_due_s = False, float("inf")
        self.link.send_mission(self.fence_upload.start(self.clock()))

    def upload_fence(self, items: tuple[FenceItem, ...], timeout_s: float = 20.0) -> CommandResult:
        """Upload ``items``, polling and ticking until the vehicle's ACK, then enable the fence (ArduPilot)."""
        self.start_fence_upload(items)
        up = self.fence_upload
        assert up is not None
        if not self.poll_until(lambda: up.state is not UploadState.SENDING, timeout_s):
            return CommandResult(False, f"fence upload: not done within {timeout_s:.1f} s")
        if up.state is UploadState.FAILED:
            return CommandResult(False, f"fence upload: {up.reason}")
        if self.config.autopilot is Autopilot.PX4:
            return CommandResult(True, f"fence uploaded ({len(items)} items; PX4 enforces it by GF_ACTION)")
        enabled = self.command(CommandLong(MAV_CMD_DO_FENCE_ENABLE, (1.0, 0, 0, 0, 0, 0, 0)), "fence enable")
        self._fence_enabled = enabled.success
        if not enabled.success:
            return enabled
        return CommandResult(True, f"fence uploaded ({len(items)} items) and enabled")

    def _on_mission(self, msg: Any, kind: str, now_s: float) -> None:
        up = self.fence_upload
        if up is None:
            return
        if kind == "MISSION_ACK":
            up.on_ack(int(msg.type), int(msg.mission_type))
            if up.reason:
                LOG.error("fence upload: %s", up.reason)
            elif up.state is UploadState.DONE:
                LOG.info("fence uploaded: %d items", len(up.items))
                if self.config.autopilot is Autopilot.ARDUPILOT and up.items == self._fence_wanted:
                    self._acks.pop(MAV_CMD_DO_FENCE_ENABLE, None)
                    self._fence_enable_due_s = now_s  # sent by the next tick
            return
        out = up.on_request(int(msg.seq), int(msg.mission_type), now_s)
        if out is not None:
            self.link.send_mission(out)

    def _tick_fence(self, now_s: float) -> None:
        self._tick_fence_enable(now_s)
        wanted, up = self._fence_wanted, self.fence_upload
        if wanted is not None and self.link_ok and now_s >= self._fence_retry_s and (
                up is None or up.items != wanted or up.state is UploadState.FAILED):
            self._fence_retry_s = now_s + FENCE_RETRY_S
            self.start_fence_upload(wanted)
            return
        if up is None or up.state is not UploadState.SENDING:
            return
        again = up.tick(now_s)
        if again is not None:
            self.link.send_mission(again)
        elif up.reason:
            LOG.error("fence upload: %s", up.reason)

    def _tick_fence_enable(self, now_s: float) -> None:
        """DO_FENCE_ENABLE for the uploaded fence until the vehicle ACCEPTS it."""
        if self._fence_enabled or self.fence_upload is None or self.fence_upload.state is not UploadState.DONE:
            return
        result = self._acks.pop(MAV_CMD_DO_FENCE_ENABLE, None)
        if result == MAV_RESULT_ACCEPTED:
            self._fence_enabled, self._fence_enable_due_s = True, float("inf")
            LOG.info("fence enabled")
            return
        if result is not None:
            self.counters.nacks += 1
            LOG.error("fence enable refused by the vehicle (%s): the fence is not enforced, nothing flies; "
                      "retrying in %.0f s", MAV_RESULT_NAMES.get(result, str(result)), FENCE_RETRY_S)
            self._fence_enable_due_s = now_s + FENCE_RETRY_S
        if self.link_ok and now_s >= self._fence_enable_due_s:
            self.link.send_command(CommandLong(MAV_CMD_DO_FENCE_ENABLE, (1.0, 0, 0, 0, 0, 0, 0)))
            self._fence_enable_due_s = now_s + self.config.ack_timeout_s

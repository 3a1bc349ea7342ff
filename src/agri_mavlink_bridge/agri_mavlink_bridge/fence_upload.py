"""The MAVLink mission protocol's upload, for a fence (ROS-free state machine).

The ground station sends MISSION_COUNT (mission type FENCE); the vehicle asks for each item with
MISSION_REQUEST_INT (or the older MISSION_REQUEST) and ends with MISSION_ACK. A request that does
not come within ``step_timeout_s`` restarts the upload with MISSION_COUNT, at most ``retries`` times
(MAVLink's mission protocol: the vehicle restarts too when it sees a new count). Any ACK other
than ACCEPTED, or the retries spent, fails the upload with the reason.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

from agri_mavlink_bridge.fence import MAV_MISSION_TYPE_FENCE, FenceItem

MAV_MISSION_ACCEPTED = 0
MISSION_RESULT_NAMES = {0: "ACCEPTED", 1: "ERROR", 2: "UNSUPPORTED_FRAME", 3: "UNSUPPORTED", 4: "NO_SPACE",
                        5: "INVALID", 13: "DENIED", 14: "OPERATION_CANCELLED", 15: "INVALID_SEQUENCE"}


class UploadState(enum.Enum):
    """Where an upload is."""

    SENDING = "sending"
    DONE = "done"
    FAILED = "failed"


@dataclass(frozen=True)
class MissionCount:
    """MISSION_COUNT to send."""

    count: int
    mission_type: int = MAV_MISSION_TYPE_FENCE


@dataclass(frozen=True)
class MissionItem:
    """MISSION_ITEM_INT to send (sequence number and the fence item)."""

    seq: int
    item: FenceItem
    mission_type: int = MAV_MISSION_TYPE_FENCE


Outgoing = MissionCount | MissionItem


@dataclass
class FenceUpload:
    """One upload of ``items``: feed it the vehicle's requests and ACKs; it says what to send."""

    items: tuple[FenceItem, ...]
    step_timeout_s: float = 1.5
    retries: int = 3
    state: UploadState = UploadState.SENDING
    reason: str = ""
    _deadline_s: float = 0.0
    _tries: int = 0
    _requested: set[int] = field(default_factory=set)

    def start(self, now_s: float) -> Outgoing:
        """The first MISSION_COUNT."""
        self._tries, self._deadline_s = 1, now_s + self.step_timeout_s
        return MissionCount(len(self.items))

    def on_request(self, seq: int, mission_type: int, now_s: float) -> Outgoing | None:
        """MISSION_REQUEST(_INT) for item ``seq``: that item (None for another mission type or a bad number)."""
        if self.state is not UploadState.SENDING or mission_type != MAV_MISSION_TYPE_FENCE:
            return None
        if not 0 <= seq < len(self.items):
            self._fail(f"the vehicle asked for item {seq} of {len(self.items)}")
            return None
        self._requested.add(seq)
        self._deadline_s = now_s + self.step_timeout_s
        return MissionItem(seq, self.items[seq])

    def on_ack(self, result: int, mission_type: int) -> None:
        """MISSION_ACK: done when ACCEPTED after every item was asked for, else failed with the vehicle's reason."""
        if self.state is not UploadState.SENDING or mission_type != MAV_MISSION_TYPE_FENCE:
            return
        if result != MAV_MISSION_ACCEPTED:
            self._fail(f"refused by the vehicle ({MISSION_RESULT_NAMES.get(result, str(result))})")
        elif len(self._requested) < len(self.items):
            self._fail(f"accepted after {len(self._requested)} of {len(self.items)} items")
        else:
            self.state = UploadState.DONE

    def tick(self, now_s: float) -> Outgoing | None:
        """A MISSION_COUNT again when the vehicle went quiet (None otherwise)."""
        if self.state is not UploadState.SENDING or now_s < self._deadline_s:
            return None
        if self._tries > self.retries:
            self._fail(f"no answer from the vehicle within {self.step_timeout_s:.1f} s, {self._tries} tries")
            return None
        self._tries += 1
        self._requested.clear()
        self._deadline_s = now_s + self.step_timeout_s
        return MissionCount(len(self.items))

    def _fail(self, why: str) -> None:
        self.state, self.reason = UploadState.FAILED, why

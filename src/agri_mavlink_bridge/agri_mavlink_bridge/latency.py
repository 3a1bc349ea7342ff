"""Link latency from MAVLink TIMESYNC, and how far ahead of "now" a reference setpoint is sampled.

The bridge sends TIMESYNC(tc1 = 0, ts1 = its monotonic time in ns); ArduPilot and PX4 answer with
tc1 = their own time and ts1 echoed (ArduPilot ``GCS_MAVLINK::handle_timesync``), so the round trip
is ``now - ts1``. :class:`LatencyEstimator` keeps the median of the last ``window`` round trips and
estimates the one-way (uplink) latency as half of it, the usual symmetric-link assumption.

A position setpoint built from a known reference trajectory reaches the autopilot one uplink
latency after it was sampled, and the autopilot moves it along its velocity and acceleration only
from when it arrives. Sampling the reference at ``t + lead`` (``lead`` = the one-way latency)
removes the lag that would otherwise cost ``speed * latency`` of tracking (7 cm at 7 m/s per 10 ms).

Clock offset (as MAVROS does with TIMESYNC): a reply's ``tc1`` is the vehicle's clock (ns since
boot) when it answered, taken to be the middle of the round trip; ``tc1 - (sent + received) / 2``
is the vehicle-minus-local offset. The reply with the shortest round trip of the window gives the
estimate (the least-delayed exchange bounds the error by half its round trip). A reply whose
offset disagrees with the estimate by more than both exchanges' half round trips (+1 ms) means a
clock jumped (a SITL or simulated vehicle slips its clock when it falls behind; an autopilot
reboots): the history is dropped and the estimate restarts from that reply. With it a telemetry
message's ``time_boot_ms`` maps to the local monotonic time it was sampled: states are stamped
with when the vehicle measured them, not when a loaded host got round to reading them.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

NS_PER_S = 1_000_000_000
MAX_PLAUSIBLE_RTT_S = 2.0
"""Round trips longer than this are stale replies (or another GCS's); they are ignored."""
BOOT_MS_WRAP = 1 << 32
"""``time_boot_ms`` is a uint32: it wraps after 49.7 days."""
MAX_SAMPLE_AGE_S = 1.0
"""A telemetry sample mapped further back than this (or into the future) is not trusted."""


@dataclass
class LatencyEstimator:
    """Median TIMESYNC round trip over the last ``window`` replies (times in monotonic s)."""

    window: int = 16
    _pending: dict[int, float] = field(default_factory=dict)
    _rtts: deque[float] = field(default_factory=deque)
    _offsets: deque[tuple[float, float]] = field(default_factory=deque)  # (round trip s, vehicle - local s)
    replies: int = 0
    ignored: int = 0
    clock_jumps: int = 0

    def request(self, now_s: float) -> int:
        """The ts1 (ns) of a TIMESYNC request sent now (at most 8 kept outstanding)."""
        ts1 = int(now_s * NS_PER_S)
        self._pending[ts1] = now_s
        while len(self._pending) > 8:
            self._pending.pop(next(iter(self._pending)))
        return ts1

    def on_reply(self, ts1_ns: int, now_s: float, tc1_ns: int = 0) -> bool:
        """A TIMESYNC reply echoing ``ts1_ns`` (``tc1_ns``: the vehicle's time in it, 0 if unknown);
        False (and counted) if it answers no request of ours."""
        sent = self._pending.pop(int(ts1_ns), None)
        if sent is None or not 0.0 <= now_s - sent <= MAX_PLAUSIBLE_RTT_S:
            self.ignored += 1
            return False
        self._rtts.append(now_s - sent)
        while len(self._rtts) > self.window:
            self._rtts.popleft()
        if tc1_ns > 0:
            rtt, offset = now_s - sent, tc1_ns * 1e-9 - 0.5 * (sent + now_s)
            if self._offsets:
                best_rtt, best = min(self._offsets)
                if abs(offset - best) > 0.5 * (rtt + best_rtt) + 1e-3:
                    self._offsets.clear()  # a clock jumped: the older exchanges describe another offset
                    self.clock_jumps += 1
            self._offsets.append((rtt, offset))
            while len(self._offsets) > self.window:
                self._offsets.popleft()
        self.replies += 1
        return True

    @property
    def clock_offset_s(self) -> float:
        """Vehicle clock minus local monotonic clock (s), from the least-delayed reply; NaN before one."""
        if not self._offsets:
            return math.nan
        return min(self._offsets)[1]

    def local_time_s(self, time_boot_ms: int, now_s: float) -> float | None:
        """The local monotonic time of a vehicle ``time_boot_ms`` (unwrapped near now); None when the
        offset is unknown or the result is not a plausible recent past."""
        offset = self.clock_offset_s
        if math.isnan(offset):
            return None
        vehicle_now_ms = (now_s + offset) * 1e3
        ms = float(time_boot_ms) + BOOT_MS_WRAP * round((vehicle_now_ms - float(time_boot_ms)) / BOOT_MS_WRAP)
        local = ms * 1e-3 - offset
        if not now_s - MAX_SAMPLE_AGE_S <= local <= now_s + 0.05:
            return None
        return min(local, now_s)

    @property
    def rtt_s(self) -> float:
        """Median round trip (s); NaN before the first reply."""
        if not self._rtts:
            return math.nan
        ordered = sorted(self._rtts)
        mid = len(ordered) // 2
        return ordered[mid] if len(ordered) % 2 else 0.5 * (ordered[mid - 1] + ordered[mid])

    @property
    def one_way_s(self) -> float:
        """Estimated uplink latency: half the median round trip (0 before the first reply)."""
        rtt = self.rtt_s
        return 0.0 if math.isnan(rtt) else 0.5 * rtt


def setpoint_lead_s(configured_s: float, estimator: LatencyEstimator) -> float:
    """How far ahead to sample the reference: ``configured_s`` if >= 0, else the measured one-way latency."""
    return configured_s if configured_s >= 0.0 else estimator.one_way_s

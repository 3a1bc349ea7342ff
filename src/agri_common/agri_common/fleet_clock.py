"""The fleet's reference clock through fleet holds (ROS-free).

Every drone's reference comes from one formation plan whose separation holds at
*equal reference time*. When one drone cannot fly its reference (link lost, a
failsafe hold, a dead controller), the others must not fly on: their reference
clock would keep running, and the drone that resumes would be sent in a straight
line to where its reference is by then, across its neighbours' lanes. So the fleet
holds as one. ``mission_node`` (the fleet supervisor) publishes the history of hold
and resume instants on ``/fleet/hold``; every consumer (controller, bridge) maps its
own time ``t`` through the same :class:`FleetClock` and gets the same reference time.

The clock's *rate* r(t) (reference seconds per second) is 1 in flight and 0 in a
hold. A hold or a resume does not step it: the rate ramps between its current value
and the target with a smoothstep, S(u) = 3u^2 - 2u^3, over ``ramp_s`` per unit of
rate change (3 s from full speed to a stop: the reference decelerates along its own
path at most 1.5 / ramp_s times its speed per second, 2 m/s^2 at the 4 m/s cruise).
A reference point at clock time t is the plan's point at tau(t), with velocity
r v(tau) and acceleration r^2 a(tau) + r' v(tau) (:meth:`FleetClock.warp`).

Reference time of a drone whose reference started at ``start_s``:
tau(t) = (t - start_s) - (L(t) - L(start_s)), L the time lost so far, the integral
of 1 - r. All times are seconds in one time base (a consumer converts the message's
stamps into its own clock first). An empty history is the identity clock.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field, replace

import numpy as np

from agri_common.errors import AgriError
from agri_common.types import FloatArray, ReferencePoint

DEFAULT_RAMP_S = 3.0
"""Seconds to ramp the rate from 1 to 0 (or back)."""

REWIND_RATE = 0.4
"""A rewind runs the reference back at this share of the planned speed on average (1.5x that at its peak)."""

SPRAY_MIN_RATE = 0.2
"""Below this share of the planned speed the controllers close the valve (a sprayer's rate
controller shuts off at a standstill rather than dose one spot)."""


class FleetClockError(AgriError, ValueError):
    """A hold history that is not a clock (unsorted instants, bad ramp)."""


@dataclass(frozen=True)
class _Ramp:
    """The rate from ``t0_s`` on: a smoothstep from r0 to r1 over ``duration_s``, then r1."""

    t0_s: float
    lost0_s: float
    r0: float
    r1: float
    duration_s: float
    rewind_s: float = 0.0
    """> 0: not a rate ramp but a rewind of the stopped reference by this many reference seconds (a
    smoothstep of tau from its value back by ``rewind_s`` over ``duration_s``, rate 0 at both ends)."""

    def lost_and_rate(self, t_s: float) -> tuple[float, float]:
        """(time lost since the clock began, rate) at ``t_s`` >= t0_s."""
        x = max(t_s - self.t0_s, 0.0)
        d = self.duration_s
        if self.rewind_s > 0.0:
            if x >= d:
                return self.lost0_s + x + self.rewind_s, 0.0
            u = x / d
            return self.lost0_s + x + self.rewind_s * _smooth(u), -self.rewind_s * 6.0 * u * (1.0 - u) / d
        if d <= 0.0 or x >= d:
            flown = (self.r0 + 0.5 * (self.r1 - self.r0)) * max(d, 0.0) + self.r1 * (x - max(d, 0.0))
            return self.lost0_s + x - flown, self.r1
        u = x / d
        flown = self.r0 * x + (self.r1 - self.r0) * d * _smooth_integral(u)
        return self.lost0_s + x - flown, self.r0 + (self.r1 - self.r0) * _smooth(u)

    def rate_dot(self, t_s: float) -> float:
        """d rate / dt at ``t_s`` (1/s)."""
        x = t_s - self.t0_s
        if self.duration_s <= 0.0 or x < 0.0 or x >= self.duration_s:
            return 0.0
        u = x / self.duration_s
        if self.rewind_s > 0.0:
            return -self.rewind_s * (6.0 - 12.0 * u) / (self.duration_s * self.duration_s)
        return (self.r1 - self.r0) * 6.0 * u * (1.0 - u) / self.duration_s


def rewind_duration_s(rewind_s: float, ramp_s: float) -> float:
    """How long a rewind by ``rewind_s`` reference seconds takes (s): at least a ramp, at most
    :data:`REWIND_RATE` on average, and no harder on tau'' than a stop ramp (1.5 / ramp_s)."""
    return max(ramp_s, math.sqrt(4.0 * rewind_s * ramp_s), rewind_s / REWIND_RATE)


def _smooth(u: float) -> float:
    return u * u * (3.0 - 2.0 * u)


def _smooth_integral(u: float) -> float:
    """Integral of S over [0, u]."""
    return u * u * u * (1.0 - 0.5 * u)


@dataclass(frozen=True)
class FleetClock:
    """Hold history -> reference-time map (see the module docstring).

    Attributes:
        instants_s: event times, non-decreasing (s).
        holds: per event, True for a hold, False for a resume. A repeat of the current
            state (a hold while holding) changes nothing.
        ramp_s: ramp duration for a full rate change (s), > 0.
        reason: why the last hold began (for logs and status).
        rewinds_s: per event (empty: none), > 0 on a hold event of a stopped fleet: run the reference
            back by that many reference seconds, along every drone's path at equal reference time
            (so that a drone that stopped behind its reference rejoins it where it is), over
            :func:`rewind_duration_s`; then the fleet stays stopped until a resume.
    """

    instants_s: tuple[float, ...] = ()
    holds: tuple[bool, ...] = ()
    ramp_s: float = DEFAULT_RAMP_S
    reason: str = ""
    rewinds_s: tuple[float, ...] = ()
    _ramps: tuple[_Ramp, ...] = field(init=False, repr=False, compare=False)
    _starts: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if len(self.instants_s) != len(self.holds):
            raise FleetClockError(f"fleet hold: {len(self.instants_s)} instants but {len(self.holds)} flags")
        if not (math.isfinite(self.ramp_s) and self.ramp_s > 0.0):
            raise FleetClockError(f"fleet hold: ramp_s must be > 0, got {self.ramp_s!r}")
        if any(not math.isfinite(t) for t in self.instants_s):
            raise FleetClockError("fleet hold: an instant is not finite")
        if any(b < a for a, b in zip(self.instants_s, self.instants_s[1:], strict=False)):
            raise FleetClockError("fleet hold: instants are not in time order")
        rewinds = self.rewinds_s or (0.0,) * len(self.holds)
        if len(rewinds) != len(self.holds) or any(not (math.isfinite(r) and r >= 0.0) for r in rewinds):
            raise FleetClockError("fleet hold: rewinds_s must be one finite value >= 0 per instant")
        ramps: list[_Ramp] = []
        rate, lost = 1.0, 0.0
        target = 1.0
        for t, hold, rewind in zip(self.instants_s, self.holds, rewinds, strict=True):
            new_target = 0.0 if hold else 1.0
            if rewind > 0.0:
                if ramps:
                    lost, rate = ramps[-1].lost_and_rate(t)
                if not hold or target != 0.0 or rate != 0.0:
                    raise FleetClockError(f"fleet hold: a rewind at {t:.3f} s needs a stopped fleet")
                ramps.append(_Ramp(t, lost, 0.0, 0.0, rewind_duration_s(rewind, self.ramp_s), rewind))
                continue
            if new_target == target:
                continue
            if ramps:
                lost, rate = ramps[-1].lost_and_rate(t)
            target = new_target
            ramps.append(_Ramp(t, lost, rate, target, self.ramp_s * abs(target - rate)))
        object.__setattr__(self, "_ramps", tuple(ramps))
        object.__setattr__(self, "_starts", tuple(r.t0_s for r in ramps))

    def stopped_at(self, t_s: float) -> bool:
        """Held, at a standstill, and not rewinding at ``t_s`` (a rewind may start)."""
        ramp = self._ramp_at(t_s)
        return ramp is not None and ramp.r1 == 0.0 and ramp.lost_and_rate(t_s)[1] == 0.0 and (
            t_s >= ramp.t0_s + ramp.duration_s)

    @property
    def hold_count(self) -> int:
        """Holds begun (rewinds not counted)."""
        return sum(1 for r in self._ramps if r.r1 == 0.0 and r.rewind_s == 0.0 and r.r0 != 0.0)

    @property
    def rewound(self) -> bool:
        """The last event is a rewind (the fleet's reference is coming back to a drone that stopped behind)."""
        return bool(self._ramps) and self._ramps[-1].rewind_s > 0.0

    @property
    def holding(self) -> bool:
        """The last event is a hold (the fleet is stopping or stopped)."""
        return bool(self._ramps) and self._ramps[-1].r1 == 0.0

    def _ramp_at(self, t_s: float) -> _Ramp | None:
        k = bisect.bisect_right(self._starts, t_s) - 1
        return self._ramps[k] if k >= 0 else None

    def lost_s(self, t_s: float) -> float:
        """Time lost to holds up to ``t_s`` (s): the integral of 1 - rate."""
        ramp = self._ramp_at(t_s)
        return 0.0 if ramp is None else ramp.lost_and_rate(t_s)[0]

    def rate(self, t_s: float) -> float:
        """Reference seconds per second at ``t_s`` (0..1)."""
        ramp = self._ramp_at(t_s)
        return 1.0 if ramp is None else ramp.lost_and_rate(t_s)[1]

    def rate_dot(self, t_s: float) -> float:
        """d rate / dt at ``t_s`` (1/s)."""
        ramp = self._ramp_at(t_s)
        return 0.0 if ramp is None else ramp.rate_dot(t_s)

    def reference_time_s(self, t_s: float, start_s: float) -> float:
        """Reference time at ``t_s`` of a reference started at ``start_s``."""
        return (t_s - start_s) - (self.lost_s(t_s) - self.lost_s(start_s))

    def reference_times_s(self, t_s: FloatArray, start_s: float) -> FloatArray:
        """:meth:`reference_time_s` of every time in ``t_s`` (analysis of recorded runs)."""
        t = np.asarray(t_s, dtype=np.float64)
        if not self._ramps:
            return t - start_s
        lost = np.fromiter((self.lost_s(float(v)) for v in t.reshape(-1)), dtype=np.float64, count=t.size)
        return (t - start_s) - (lost.reshape(t.shape) - self.lost_s(start_s))

    def held_at(self, t_s: float) -> bool:
        """The fleet is in a hold at ``t_s`` (stopping, stopped, or not yet back at full rate)."""
        ramp = self._ramp_at(t_s)
        return ramp is not None and (ramp.r1 == 0.0 or ramp.lost_and_rate(t_s)[1] < 1.0)

    def warp(self, ref: ReferencePoint, t_s: float) -> ReferencePoint:
        """The plan's point ``ref`` (sampled at the reference time of ``t_s``) as flown on this clock:
        velocity and yaw rate scaled by the rate, acceleration r^2 a + r' v, and the valve shut while
        the rate is below :data:`SPRAY_MIN_RATE`."""
        r = self.rate(t_s)
        r_dot = self.rate_dot(t_s)
        if r == 1.0 and r_dot == 0.0:
            return ref
        return replace(ref, velocity_mps=r * ref.velocity_mps,
                       acceleration_mps2=r * r * ref.acceleration_mps2 + r_dot * ref.velocity_mps,
                       yaw_rate_radps=r * ref.yaw_rate_radps, spray=ref.spray and r >= SPRAY_MIN_RATE)

    def shifted(self, offset_s: float) -> FleetClock:
        """The same clock in another time base (every instant plus ``offset_s``)."""
        return FleetClock(tuple(t + offset_s for t in self.instants_s), self.holds, self.ramp_s, self.reason,
                          self.rewinds_s)

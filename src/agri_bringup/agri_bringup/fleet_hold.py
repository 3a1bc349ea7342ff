"""The fleet hold supervisor (ROS-free; mission_node's ``fleet_hold`` for the MAVLink backends).

The formation's separation holds at equal reference time, so the fleet must stop as one
when any drone stops flying its reference, and go on as one. Each bridge reports whether
it is flying its reference (``/drone_<i>/flight_health``: link up, streaming the reference in
GUIDED/OFFBOARD, no failsafe hold), and, in a hold, how far behind its reference it stopped.
The supervisor:

- watches a drone once it has reported ok after the fleet start (a drone still taking off,
  or one the start barrier left behind, cannot hold the others), until its mission is done
  (landing, landed, or 100 %);
- holds the fleet when a watched drone reports not ok, or reports nothing for
  ``stale_s`` (a dead bridge);
- once every watched drone's link is back and the fleet has stopped, rewinds the fleet's
  reference by the largest *rejoin lag* (a drone whose link dropped stopped where it was,
  several metres behind the reference the others flew on to; it waits there). The whole
  fleet flies back along its paths at equal reference time, so the plan's separation and
  keep-out clearance hold all the way, until the reference reaches that drone; no drone
  flies a straight line across the others' lanes to rejoin. One rewind per hold;
- lets the operator *release* a drone that will not come back (``/fleet/release``): it is no
  longer watched and the fleet goes on without it;
- resumes it once the fleet has stopped (no ramp or rewind under way) and every watched
  drone has been ok for ``resume_after_s`` since, without a break.

Every decision appends an instant to the fleet's hold history
(:class:`agri_common.fleet_clock.FleetClock`), which mission_node publishes on
``/fleet/hold``; the controllers and bridges ramp their one reference clock down and up
through it. Times are seconds of one clock (wall time in the MAVLink backends).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from agri_bringup.errors import MissionConfigError
from agri_common.fleet_clock import DEFAULT_RAMP_S, FleetClock
from agri_mavlink_bridge.rejoin import MIN_REJOIN_LAG_S


@dataclass(frozen=True)
class HoldConfig:
    """Supervisor parameters (s)."""

    n_drones: int
    stale_s: float = 1.5
    """No report for this long: the drone's bridge is taken as dead (its 2 Hz report missed 3 times)."""
    resume_after_s: float = 2.0
    """Every watched drone ok for this long before the fleet goes on (a flapping link does not
    start and stop the fleet every second)."""
    ramp_s: float = DEFAULT_RAMP_S
    min_rewind_s: float = MIN_REJOIN_LAG_S
    """Rejoin lags below this need no rewind: the bridge flies such a drone to its reference itself."""

    def __post_init__(self) -> None:
        if self.n_drones < 1:
            raise MissionConfigError(f"fleet hold needs n_drones >= 1, got {self.n_drones}")
        for name in ("stale_s", "resume_after_s", "ramp_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise MissionConfigError(f"fleet hold {name} must be > 0 and finite, got {value!r}")


@dataclass(frozen=True)
class HoldEvent:
    """A decision: the new hold history, and what to log."""

    clock: FleetClock
    hold: bool
    drones: tuple[int, ...]
    """The drones that caused a hold (empty for a resume)."""
    message: str


class FleetHoldSupervisor:
    """Hold and resume decisions for one fleet (see the module doc)."""

    def __init__(self, config: HoldConfig) -> None:
        self.config = config
        self._ok: dict[int, bool] = {}
        self._link: dict[int, bool] = {}
        self._lag_s: dict[int, float] = {}
        self._rewound = False
        self._hold_s = math.nan
        self._heard_s: dict[int, float] = {}
        self.watched: set[int] = set()
        self.done: set[int] = set()
        self.released: set[int] = set()
        """Drones the operator released (``/fleet/release``)."""
        self._instants: list[float] = []
        self._holds: list[bool] = []
        self._rewinds: list[float] = []
        self._reason = ""
        self._all_ok_since_s: float | None = None

    @property
    def holding(self) -> bool:
        """The fleet is held."""
        return bool(self._holds) and self._holds[-1]

    @property
    def clock(self) -> FleetClock:
        """The hold history so far."""
        return FleetClock(tuple(self._instants), tuple(self._holds), self.config.ramp_s, self._reason,
                          tuple(self._rewinds))

    def on_health(self, drone_id: int, ok: bool, now_s: float, link_ok: bool | None = None,
                  rejoin_lag_s: float = 0.0) -> None:
        """Drone ``drone_id``'s bridge reports whether it flies its reference (``ok``), whether its link is
        up (default: ``ok``), and how far behind its reference it stopped (reference s)."""
        if not 0 <= drone_id < self.config.n_drones:
            return
        self._ok[drone_id] = ok
        self._link[drone_id] = ok if link_ok is None else link_ok
        self._lag_s[drone_id] = rejoin_lag_s if math.isfinite(rejoin_lag_s) else 0.0
        self._heard_s[drone_id] = now_s
        if ok:
            self.watched.add(drone_id)

    def release(self, drone_id: int) -> str:
        """The operator takes ``drone_id`` out of the watch (it will not come back); returns what was done.
        Raises MissionConfigError for a drone not in the fleet."""
        if not 0 <= drone_id < self.config.n_drones:
            raise MissionConfigError(f"drone {drone_id} is not in the fleet of {self.config.n_drones}")
        self.released.add(drone_id)
        self.done.add(drone_id)
        return (f"drone {drone_id} released from the fleet hold: the fleet goes on without it; land or return it "
                "by hand")

    def mark_done(self, drone_id: int) -> None:
        """Drone ``drone_id`` has finished its reference (landing or landed): it no longer holds the fleet."""
        self.done.add(drone_id)

    def bad(self, now_s: float) -> dict[int, str]:
        """Watched drones that do not fly their reference, and why."""
        out: dict[int, str] = {}
        for i in sorted(self.watched - self.done):
            quiet_s = now_s - self._heard_s.get(i, -math.inf)
            if quiet_s > self.config.stale_s:
                out[i] = f"no report from its bridge for {quiet_s:.1f} s"
            elif not self._ok.get(i, False):
                out[i] = "not flying its reference (link lost, failsafe hold or not in GUIDED)"
        return out

    def step(self, now_s: float) -> HoldEvent | None:
        """Decide at ``now_s``: a hold, a resume, or nothing (None)."""
        bad = self.bad(now_s)
        if not self.holding:
            if not bad:
                return None
            self._reason = "; ".join(f"drone {i}: {why}" for i, why in bad.items())
            self._append(now_s, True)
            self._hold_s = now_s
            self._all_ok_since_s = None
            self._rewound = False
            return HoldEvent(self.clock, True, tuple(bad), f"fleet hold: {self._reason}")
        rewind = self._rewind(now_s)
        if rewind is not None:
            return rewind
        if bad or not self.clock.stopped_at(now_s):
            self._all_ok_since_s = None
            return None
        if self._all_ok_since_s is None:
            self._all_ok_since_s = now_s
        if now_s - self._all_ok_since_s < self.config.resume_after_s:
            return None
        held_s = now_s - self._hold_s
        self._append(now_s, False)
        back_s = self.config.resume_after_s
        return HoldEvent(self.clock, False, (),
                         f"fleet resumes after {held_s:.1f} s (every drone flying its reference for {back_s:.1f} s)")

    def _rewind(self, now_s: float) -> HoldEvent | None:
        """Once per hold: every watched drone's link up and fresh, the fleet stopped, and a drone behind."""
        if self._rewound or not self.clock.stopped_at(now_s):
            return None
        live = self.watched - self.done
        if any(not self._link.get(i, False) or now_s - self._heard_s.get(i, -math.inf) > self.config.stale_s
               for i in live):
            return None
        lags = {i: self._lag_s.get(i, 0.0) for i in live}
        worst = max(lags, key=lambda i: lags[i], default=None)
        if worst is None or lags[worst] < self.config.min_rewind_s:
            return None
        self._rewound = True
        self._append(now_s, True, lags[worst])
        return HoldEvent(self.clock, True, (), f"fleet rewinds {lags[worst]:.1f} s of reference along its paths: "
                                                f"drone {worst} stopped that far behind and rejoins where it is")

    def _append(self, now_s: float, hold: bool, rewind_s: float = 0.0) -> None:
        t = max(now_s, self._instants[-1]) if self._instants else now_s
        self._instants.append(t)
        self._holds.append(hold)
        self._rewinds.append(rewind_s)

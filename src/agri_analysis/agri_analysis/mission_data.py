"""Extract a mission from a bag: the field, each drone's state series, its
references with their start times, and the planner's runs.

Conventions (ARCHITECTURE.md):

- States come from ``/drone_<i>/state`` and/or ``/fleet/state``; a state resent in
  lockstep (same drone, step and stamp) counts once. State time is
  ``header.stamp`` (sim time under ``/clock``).
- A reference ``/drone_<i>/reference`` with a non-zero ``header.stamp`` starts at
  that time. With a zero stamp it starts at the time of the first state the
  controller answered with it: the state whose step is that of the drone's first
  command (``/drone_<i>/command`` or inside ``/fleet/command``) logged at or after
  the reference; without recorded commands, the first state logged at or after it.
  A later reference replaces the earlier one from its start time on.
- A drone's *first* reference is the one its first command (non-hold) answered
  with: a controller does not answer before it holds a reference (lockstep,
  ``require_reference``). So its start is the state of that first command's step,
  even when the recorder received the latched reference after the commands began
  (a recorder discovers new topics every 0.5 s wall: a late transient-local
  delivery logged the reference 1.1 s of sim time late, and its clock shifted by
  that much made a 4.4 m tracking error out of a 0.2 m one).
- MAVLink backends: a bridge announces the time of its reference's t = 0 on
  ``/drone_<i>/reference_start`` (after the autopilot's own take-off; the
  controllers start their clock there too). Where a drone has announcements, a
  reference starts at the first one logged at or after it (else the last before it),
  whatever its stamp and commands. Fleet holds: the last ``/fleet/hold`` in the bag is
  the hold history every reference ran on (:class:`agri_common.fleet_clock.FleetClock`;
  the reference time of a state is its time minus the time lost to holds since the
  reference's start).
- A drone whose states carry ``link_ok`` (MAVLink bridges; the sim sets it true) loses the
  states published without a link: they repeat the last known position (2 Hz, so the
  controllers see the loss), and counting them as measurements put a drone 3 m from a
  neighbour it was in fact 6 m from.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from agri_analysis.bag_io import NS_PER_S, BagReader
from agri_analysis.errors import BagError, MissingTopicError
from agri_common.field import Field
from agri_common.fleet_clock import FleetClock, FleetClockError
from agri_common.msg_convert import field_from_msg, fleet_hold_from_msg, time_to_ns, trajectory_from_msg
from agri_common.trajectory import Trajectory
from agri_common.types import BoolArray, FloatArray, IntArray

FIELD_TOPIC = "/fleet/field"
PLAN_INFO_TOPIC = "/fleet/plan_info"
FLEET_STATE_TOPIC = "/fleet/state"
FLEET_COMMAND_TOPIC = "/fleet/command"
FLEET_HOLD_TOPIC = "/fleet/hold"
_DRONE_TOPIC = re.compile(r"^/drone_(\d+)/(state|reference|command|reference_start)$")
PROGRESS_MIN_MESSAGES = 20_000
"""Bags with at least this many relevant messages show a progress bar (on a terminal)."""


@dataclass(frozen=True)
class DroneSeries:
    """States of one drone, in time order, one per (step, stamp)."""

    drone_id: int
    t_s: FloatArray
    step: IntArray
    position_m: FloatArray  # (N, 3) ENU
    spraying: BoolArray
    landed: BoolArray

    @property
    def n(self) -> int:
        """Number of states."""
        return int(self.t_s.shape[0])


@dataclass(frozen=True)
class ReferenceSegment:
    """A reference trajectory, the absolute time of its ``time_from_start = 0`` (s), and the fleet's
    hold history it ran on (``/fleet/hold``; none: the identity clock)."""

    trajectory: Trajectory
    t0_s: float
    clock: FleetClock = field(default_factory=FleetClock)

    def reference_times_s(self, t_s: FloatArray) -> FloatArray:
        """The reference time of each absolute time in ``t_s`` (s)."""
        return self.clock.reference_times_s(t_s, self.t0_s)

    def end_s(self, until_s: float) -> float:
        """Absolute time at which the reference ends, with the holds recorded up to ``until_s``."""
        return self.t0_s + self.trajectory.duration_s + self.clock.lost_s(until_s) - self.clock.lost_s(self.t0_s)


@dataclass(frozen=True)
class PlanRecord:
    """One ``agri_msgs/PlanInfo``."""

    plan_id: int
    method: str
    planning_time_s: float
    path_length_m: float
    duration_s: float
    reached: bool
    message: str


@dataclass(frozen=True)
class MissionData:
    """Everything the report needs, from one bag."""

    source: Path
    field: Field
    drones: tuple[DroneSeries, ...]
    references: tuple[tuple[ReferenceSegment, ...], ...]  # aligned with ``drones``
    plans: tuple[PlanRecord, ...]


@dataclass
class _Acc:
    states: dict[tuple[int, int], tuple[float, float, float, float, bool, bool, int, bool]] = field(
        default_factory=dict)
    refs: list[tuple[int, int, Any]] = field(default_factory=list)  # (log ns, stamp ns, msg)
    commands: list[tuple[int, int]] = field(default_factory=list)  # (log ns, step), hold excluded
    state_logs: list[tuple[int, int, float]] = field(default_factory=list)  # (log ns, step, t_s)
    starts: list[tuple[int, float]] = field(default_factory=list)  # (log ns, announced t0 s): reference_start


def _add_state(acc: dict[int, _Acc], msg: Any, log_ns: int) -> None:
    a = acc.setdefault(int(msg.drone_id), _Acc())
    stamp = time_to_ns(msg.header.stamp)
    key = (int(msg.step), stamp)
    t_s = (stamp if stamp else log_ns) / NS_PER_S
    if key not in a.states:
        p = msg.position
        a.states[key] = (t_s, p.x, p.y, p.z, bool(msg.spraying), bool(msg.landed), int(msg.step),
                         bool(getattr(msg, "link_ok", True)))
    a.state_logs.append((log_ns, int(msg.step), t_s))


def _add_command(acc: dict[int, _Acc], msg: Any, log_ns: int) -> None:
    if not msg.hold:
        acc.setdefault(int(msg.drone_id), _Acc()).commands.append((log_ns, int(msg.step)))


def _series(drone_id: int, a: _Acc) -> DroneSeries:
    rows = sorted(a.states.values())
    if any(r[7] for r in rows):  # a publisher that sets link_ok: a state without a link repeats the last
        rows = [r for r in rows if r[7]]  # known position (a MAVLink bridge, 2 Hz): not a measurement
    arr = np.array([r[:4] for r in rows], dtype=np.float64).reshape(-1, 4)
    return DroneSeries(
        drone_id=drone_id, t_s=arr[:, 0], step=np.array([r[6] for r in rows], dtype=np.int64),
        position_m=arr[:, 1:4], spraying=np.array([r[4] for r in rows], dtype=np.bool_),
        landed=np.array([r[5] for r in rows], dtype=np.bool_),
    )


def _start_time(a: _Acc, log_ns: int, stamp_ns: int, first: bool) -> float | None:
    if a.starts:
        later = [t0 for s_log, t0 in sorted(a.starts) if s_log >= log_ns]
        return later[0] if later else max(a.starts)[1]
    if stamp_ns:
        return stamp_ns / NS_PER_S
    step_time: dict[int, float] = {}
    for _, step, t_s in a.state_logs:
        step_time.setdefault(step, t_s)
    for c_log, step in a.commands:
        if (first or c_log >= log_ns) and step in step_time:
            return step_time[step]
    for s_log, _, t_s in a.state_logs:
        if s_log >= log_ns:
            return t_s
    return None


def _segments(drone_id: int, a: _Acc, source: Path, clock: FleetClock) -> tuple[ReferenceSegment, ...]:
    out = []
    for k, (log_ns, stamp_ns, msg) in enumerate(sorted(a.refs, key=lambda r: r[0])):
        t0 = _start_time(a, log_ns, stamp_ns, first=k == 0)
        if t0 is None:
            continue  # never answered: the drone did not fly it
        try:
            out.append(ReferenceSegment(trajectory_from_msg(msg), t0, clock))
        except ValueError as exc:
            raise BagError(f"{source}: /drone_{drone_id}/reference is malformed ({exc})") from exc
    return tuple(sorted(out, key=lambda s: s.t0_s))


def load_mission(path: str | Path, progress: bool | None = None) -> MissionData:
    """Read a bag into :class:`MissionData` (raises BagError / MissingTopicError)."""
    with BagReader(path) as bag:
        topics = bag.topics()
        wanted = [t for t in topics if _DRONE_TOPIC.match(t)] + [
            t for t in (FIELD_TOPIC, PLAN_INFO_TOPIC, FLEET_STATE_TOPIC, FLEET_COMMAND_TOPIC, FLEET_HOLD_TOPIC)
            if t in topics
        ]
        if FIELD_TOPIC not in topics:
            raise MissingTopicError(f"{bag.path}: no {FIELD_TOPIC} topic; the report needs the field")
        if not any(t.endswith("/state") for t in wanted):
            raise MissingTopicError(f"{bag.path}: no /drone_<i>/state nor {FLEET_STATE_TOPIC} topic")
        total = bag.count(wanted)
        show = (total >= PROGRESS_MIN_MESSAGES) if progress is None else progress
        field_msg: Any = None
        hold_msg: Any = None
        plans: list[PlanRecord] = []
        acc: dict[int, _Acc] = {}
        bar = tqdm(total=total, desc="reading bag", unit="msg", disable=True if not show else None, leave=False)
        for topic, log_ns, msg in bag.messages(wanted):
            bar.update()
            m = _DRONE_TOPIC.match(topic)
            if m is not None:
                kind = m.group(2)
                if kind == "state":
                    _add_state(acc, msg, log_ns)
                elif kind == "command":
                    _add_command(acc, msg, log_ns)
                elif kind == "reference_start":
                    acc.setdefault(int(m.group(1)), _Acc()).starts.append((log_ns, time_to_ns(msg) / NS_PER_S))
                else:
                    acc.setdefault(int(m.group(1)), _Acc()).refs.append(
                        (log_ns, time_to_ns(msg.header.stamp), msg)
                    )
            elif topic == FLEET_STATE_TOPIC:
                for d in msg.drones:
                    _add_state(acc, d, log_ns)
            elif topic == FLEET_COMMAND_TOPIC:
                for c in msg.commands:
                    _add_command(acc, c, log_ns)
            elif topic == FIELD_TOPIC:
                field_msg = msg
            elif topic == FLEET_HOLD_TOPIC:
                hold_msg = msg  # each one carries the whole history so far
            elif topic == PLAN_INFO_TOPIC:
                plans.append(PlanRecord(
                    int(msg.plan_id), str(msg.method), float(msg.planning_time_s), float(msg.path_length_m),
                    float(msg.duration_s), bool(msg.reached), str(msg.message),
                ))
        bar.close()
        if field_msg is None:
            raise MissingTopicError(f"{bag.path}: {FIELD_TOPIC} has no message")
        try:
            fld = field_from_msg(field_msg, source=f"{bag.path}:{FIELD_TOPIC}")
        except ValueError as exc:
            raise BagError(f"{bag.path}: {FIELD_TOPIC} is not a valid field ({exc})") from exc
        try:
            clock = FleetClock() if hold_msg is None else fleet_hold_from_msg(hold_msg)
        except FleetClockError as exc:
            raise BagError(f"{bag.path}: {FLEET_HOLD_TOPIC} is not a hold history ({exc})") from exc
        ids = sorted(i for i, a in acc.items() if a.states)
        if not ids:
            raise MissingTopicError(f"{bag.path}: the state topics have no message")
        return MissionData(
            source=bag.path, field=fld, drones=tuple(_series(i, acc[i]) for i in ids),
            references=tuple(_segments(i, acc[i], bag.path, clock) for i in ids), plans=tuple(plans),
        )

"""Per-drone controller runtime: the logic that controller_node and controller_container share.

ROS-free. It holds one controller (SMC or PID), the drone's reference trajectory
and the lockstep bookkeeping of ARCHITECTURE.md "Lockstep protocol":

- each state ``k`` is answered with exactly one command for step ``k``; a state
  ``k`` seen again gets the very same command back; older steps get none;
- with ``require_reference`` nothing is answered before a reference arrives;
- a reference with a zero stamp starts at the time of the first state answered
  with it, else at its stamp (absolute sim time of time_from_start = 0);
- with ``start_from_vehicle`` it starts at the time the vehicle side gives
  (:meth:`ControllerRuntime.set_start`: the MAVLink bridge's ``reference_start``,
  once its autopilot has taken off and the reference is being flown); until then
  the drone waits: zero thrust on the ground, a hold where it is in the air, spray
  off, status IDLE or TAKEOFF at 0 %;
- without a reference a landed drone stays on the ground (zero thrust, no spray)
  and an airborne one holds where it is;
- past the end the last point is held; if the last phase is LANDING the drone
  descends at ``landing_speed_mps`` above the last point until it is landed, then
  idles on the ground with zero thrust;
- real-time mode: :meth:`tick` commands a hold when the state is older than
  ``state_timeout_s``;
- the reference clock runs through the fleet's holds (:meth:`ControllerRuntime.set_fleet_clock`,
  :mod:`agri_common.fleet_clock`): in a fleet hold the reference slows to a stop along its
  path with the other drones' and goes on with them (after a rewind, from further back);
  the valve shuts near the standstill and while the reference runs back, stays shut over
  what this drone has sprayed already (the largest reference time its vehicle reported
  spraying at), and the status says "fleet hold".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from agri_common.fleet_clock import FleetClock
from agri_common.trajectory import Trajectory
from agri_common.types import GRAVITY_MPS2, ControlCommand, Controller, DroneStateCore, Phase, ReferencePoint
from agri_smc_controller.errors import ControllerConfigError

_ZERO3 = np.zeros(3)
_ZERO3.setflags(write=False)
_GROUND_PHASES = (Phase.LANDING, Phase.LANDED)


@dataclass(frozen=True)
class RuntimeConfig:
    """Protocol options of one drone's runtime."""

    lockstep: bool = True
    require_reference: bool = True
    state_timeout_s: float = 0.5
    landing_speed_mps: float = 0.5
    """Descent speed after the end of a trajectory whose last phase is LANDING (m/s)."""
    start_from_vehicle: bool = False
    """The reference clock starts at :meth:`ControllerRuntime.set_start` (the vehicle side), not at
    the first state answered: a MAVLink autopilot takes off on its own first."""

    def __post_init__(self) -> None:
        for name in ("state_timeout_s", "landing_speed_mps"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ControllerConfigError(f"runtime {name} must be > 0 and finite, got {value!r}")


@dataclass(frozen=True)
class StatusReport:
    """What /drone_<i>/mission_status carries."""

    phase: Phase
    progress_pct: float
    detail: str = ""


def ground_command() -> ControlCommand:
    """Motors idle on the ground: zero thrust and moment, spray off."""
    return ControlCommand(thrust_world_n=_ZERO3, collective_thrust_n=0.0, moment_body_nm=_ZERO3,
                          attitude_setpoint_rad=_ZERO3)


def hold_command(state: DroneStateCore) -> ControlCommand:
    """A hold request: the vehicle's own hold law takes over; hover thrust as a fallback."""
    weight = state.mass_kg * GRAVITY_MPS2
    att = np.array([0.0, 0.0, float(state.attitude_rad[2])])
    return ControlCommand(thrust_world_n=np.array([0.0, 0.0, weight]), collective_thrust_n=weight,
                          moment_body_nm=_ZERO3, attitude_setpoint_rad=att, spray=False, hold=True)


class ControllerRuntime:
    """One drone: controller + reference + lockstep/hold/landing logic (see module doc)."""

    def __init__(self, drone_id: int, controller: Controller, config: RuntimeConfig | None = None) -> None:
        self.drone_id = int(drone_id)
        self.controller = controller
        self.config = RuntimeConfig() if config is None else config
        self._traj: Trajectory | None = None
        self._stamp_s: float | None = None
        self._start_s: float | None = None
        self._vehicle_start_s: float | None = None
        self._last_step = -1
        self._last_cmd: ControlCommand | None = None
        self._status = StatusReport(Phase.IDLE, 0.0, "no reference")
        self._state: DroneStateCore | None = None
        self._state_t_s = 0.0
        self._state_rx_s = -math.inf
        self._state_used = False
        self._hover_target: ReferencePoint | None = None
        self._tracked: ReferencePoint | None = None
        self._fleet_clock = FleetClock()
        self._sprayed_to_s = -math.inf
        """Largest reference time at which the vehicle reported its valve open (the rewind does not re-spray)."""
        self.stale = False

    def replace_controller(self, controller: Controller) -> None:
        """Swap the controller (new gains or method); the reference and step bookkeeping stay."""
        self.controller = controller

    # ------------------------------------------------------------- reference
    @property
    def has_reference(self) -> bool:
        """A reference trajectory is held."""
        return self._traj is not None

    @property
    def start_time_s(self) -> float | None:
        """Absolute time of the reference's time_from_start = 0 (None until known)."""
        return self._start_s

    def set_reference(self, trajectory: Trajectory, stamp_s: float = 0.0) -> None:
        """Take a new reference; ``stamp_s`` 0 means "start at the next answered state"."""
        self._traj = trajectory
        self._stamp_s = stamp_s if stamp_s > 0.0 else None
        self._start_s = self._vehicle_start_s if self.config.start_from_vehicle else self._stamp_s
        self._hover_target = None
        self._sprayed_to_s = -math.inf
        self.controller.reset()

    def set_start(self, start_s: float) -> None:
        """With ``start_from_vehicle``: the absolute time of the reference's t = 0, from the vehicle side
        (it holds for the next reference too, until a new one comes). Ignored otherwise."""
        if not self.config.start_from_vehicle:
            return
        self._vehicle_start_s = float(start_s)
        self._start_s = self._vehicle_start_s

    def set_fleet_clock(self, clock: FleetClock) -> None:
        """The fleet's hold history, its instants in this runtime's time base (the states' stamps)."""
        self._fleet_clock = clock

    # ------------------------------------------------------------- lockstep
    @property
    def last_step(self) -> int:
        """Step of the last answered state (-1 before the first)."""
        return self._last_step

    def on_state(self, step: int, t_s: float, state: DroneStateCore) -> ControlCommand | None:
        """Lockstep answer to state ``step`` at sim time ``t_s``; None when not to answer."""
        if step == self._last_step and self._last_cmd is not None:
            return self._last_cmd
        if step < self._last_step:
            return None
        if self.config.require_reference and self._traj is None:
            return None
        cmd = self.compute(t_s, state)
        self._last_step = step
        self._last_cmd = cmd
        return cmd

    # ------------------------------------------------------------- real time
    def store_state(self, t_s: float, state: DroneStateCore, received_s: float) -> None:
        """Real-time mode: remember the latest state (time ``t_s``, received at ``received_s``)."""
        self._state, self._state_t_s, self._state_rx_s = state, t_s, received_s
        self._state_used = False

    def tick(self, now_s: float) -> ControlCommand | None:
        """Real-time mode: command from the latest state, or a hold when it is stale."""
        state = self._state
        if state is None:
            return None
        if now_s - self._state_rx_s > self.config.state_timeout_s:
            self.stale = True
            self._status = StatusReport(Phase.HOLD, self._status.progress_pct, "stale state")
            self._last_cmd = hold_command(state)
            return self._last_cmd
        self.stale = False
        if self._state_used and self._last_cmd is not None:
            return self._last_cmd
        if self.config.require_reference and self._traj is None:
            return None
        self._last_cmd = self.compute(self._state_t_s, state)
        self._state_used = True
        return self._last_cmd

    # ------------------------------------------------------------- control
    def status(self) -> StatusReport:
        """Mission status after the last computed command."""
        return self._status

    @property
    def tracked(self) -> ReferencePoint | None:
        """The reference point of the last computed command (None when idling without one)."""
        return self._tracked

    def _track(self, t_s: float, state: DroneStateCore, ref: ReferencePoint) -> ControlCommand:
        self._tracked = ref
        return self.controller.update(t_s, state, ref)

    def compute(self, t_s: float, state: DroneStateCore) -> ControlCommand:
        """The command for ``state`` at ``t_s`` (no lockstep bookkeeping)."""
        traj = self._traj
        self._tracked = None
        if traj is None:
            return self._no_reference(t_s, state)
        if self._start_s is None:
            if self.config.start_from_vehicle:
                return self._wait_for_start(t_s, state)
            self._start_s = t_s
        clock = self._fleet_clock
        tau = clock.reference_time_s(t_s, self._start_s)
        progress = 100.0 * min(max(tau / traj.duration_s, 0.0), 1.0) if traj.duration_s > 0 else 100.0
        last_phase = Phase(int(traj.phase[-1]))
        if tau >= traj.duration_s:
            if last_phase in _GROUND_PHASES:
                return self._land(t_s, state, traj, progress)
            ref = traj.sample(tau)
            self._status = StatusReport(Phase.HOLD if state.holding else ref.phase, progress, "end of trajectory")
            return self._track(t_s, state, ref)
        ref = clock.warp(traj.sample(tau), t_s)
        if ref.spray and tau <= self._sprayed_to_s:
            ref = replace(ref, spray=False)  # flown again after a rewind: sprayed already
        if state.spraying:
            self._sprayed_to_s = max(self._sprayed_to_s, tau)
        if state.landed and ref.phase in _GROUND_PHASES:
            self._tracked = ref
            self._status = StatusReport(Phase.LANDED, progress, "landed")
            return ground_command()
        detail = f"fleet hold: {clock.reason}" if clock.held_at(t_s) else ""
        self._status = StatusReport(Phase.HOLD if state.holding else ref.phase, progress, detail)
        return self._track(t_s, state, ref)

    def _land(self, t_s: float, state: DroneStateCore, traj: Trajectory, progress: float) -> ControlCommand:
        if state.landed:
            self._status = StatusReport(Phase.LANDED, progress, "landed")
            return ground_command()
        last = traj.position_m[-1]
        # Velocity-mode descent: the height error is zero, the reference sinks at landing_speed_mps.
        ref = ReferencePoint(position_m=np.array([last[0], last[1], float(state.position_m[2])]),
                             velocity_mps=np.array([0.0, 0.0, -self.config.landing_speed_mps]),
                             yaw_rad=float(traj.yaw_rad[-1]), phase=Phase.LANDING)
        self._status = StatusReport(Phase.LANDING, progress, "descending to touchdown")
        return self._track(t_s, state, ref)

    def _wait_for_start(self, t_s: float, state: DroneStateCore) -> ControlCommand:
        """A reference is held but the vehicle has not started it: idle on the ground, hold in the air."""
        cmd = self._no_reference(t_s, state)
        phase = Phase.IDLE if state.landed else Phase.TAKEOFF
        self._status = StatusReport(phase, 0.0, "waiting for the vehicle to start the reference")
        return cmd

    def _no_reference(self, t_s: float, state: DroneStateCore) -> ControlCommand:
        if state.landed:
            self._status = StatusReport(Phase.IDLE, 0.0, "no reference: on the ground")
            self._hover_target = None
            return ground_command()
        if self._hover_target is None:
            self._hover_target = ReferencePoint(position_m=state.position_m.copy(),
                                                yaw_rad=float(state.attitude_rad[2]), phase=Phase.HOLD)
        self._status = StatusReport(Phase.HOLD, 0.0, "no reference: hovering in place")
        return self._track(t_s, state, self._hover_target)

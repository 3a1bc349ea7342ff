"""Offline lockstep runner: a fleet flown by a list of controllers through their
references, step by step exactly as the ROS graph does in lockstep mode.

Step semantics, identical to ``sim_node`` in lockstep:

1. the sim is at state ``k`` (time t_k = k / control_rate_hz) and publishes it;
2. controller i answers with command ``k``:
   ``update(t_k, state_i_k, reference_i.sample(t_k - t_ref_i))``;
3. the sim holds command ``k`` over [t_k, t_k+1) and integrates;
4. the sim is at state ``k + 1``.

Reference time follows the ARCHITECTURE contract for a Trajectory whose stamp is
zero: ``t_ref_i`` is the time of the first state the controller answers with it
(``reference_start_s=None``, here t of the first step run); a number gives an
absolute sim time instead. The ROS run (state messages carry exact float64) and
this runner make the same calls in the same order, so with the same seed they
produce the same trajectories.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from agri_common.trajectory import Trajectory
from agri_common.types import BoolArray, ControlCommand, Controller, DroneStateCore, FloatArray, ReferencePoint
from agri_common.vehicle import VehicleParams
from agri_sim import kernels
from agri_sim.dynamics import NC, NX, PlantParams
from agri_sim.errors import SimConfigError
from agri_sim.fleet import FleetSim, HoverGains


@dataclass(frozen=True)
class RunLog:
    """What an offline run produced.

    Attributes:
        t_s: (K + 1,) times of states 0..K (s).
        x: (K + 1, n, 17) states (layout in :mod:`agri_sim.dynamics`).
        holding: (K + 1, n) holding flag of each state.
        landed: (K + 1, n) landed flag of each state.
        first_step: step index of ``t_s[0]``.
    """

    t_s: FloatArray
    x: FloatArray
    holding: BoolArray
    landed: BoolArray
    first_step: int

    @property
    def position_m(self) -> FloatArray:
        """(K + 1, n, 3) positions (m)."""
        out: FloatArray = self.x[:, :, 0:3]
        return out


def run_lockstep(
    sim: FleetSim, controllers: Sequence[Controller], references: Sequence[Trajectory], n_steps: int,
    reference_start_s: float | None = None,
) -> RunLog:
    """Run ``n_steps`` lockstep steps from the sim's current state (see module doc)."""
    if len(controllers) != sim.n or len(references) != sim.n:
        raise SimConfigError(f"need {sim.n} controllers and references, got {len(controllers)}, {len(references)}")
    if n_steps < 0:
        raise SimConfigError(f"n_steps={n_steps} must be >= 0")
    t_ref = sim.t_s if reference_start_s is None else reference_start_s
    t_log = np.empty(n_steps + 1)
    x_log = np.empty((n_steps + 1, sim.n, NX))
    hold_log = np.empty((n_steps + 1, sim.n), dtype=np.bool_)
    land_log = np.empty((n_steps + 1, sim.n), dtype=np.bool_)
    first = sim.step_index
    for j in range(n_steps + 1):
        t_log[j], x_log[j], hold_log[j], land_log[j] = sim.t_s, sim.state_array(), sim.holding, sim.landed
        if j == n_steps:
            break
        t_k = sim.t_s
        states = sim.states()
        commands = [
            ctrl.update(t_k, state, ref.sample(t_k - t_ref))
            for ctrl, state, ref in zip(controllers, states, references, strict=True)
        ]
        sim.step(commands)
    return RunLog(t_s=t_log, x=x_log, holding=hold_log, landed=land_log, first_step=first)


class HoverTrackController:
    """The sim's simple cascaded PD hover-and-track law as a :class:`Controller`
    (the same law the sim uses for holds; used by the benchmark and the tests).

    It tracks the reference position with velocity feed-forward and the reference
    yaw, and passes the reference spray set-point through. Stateless.
    """

    def __init__(self, vehicle: VehicleParams, gains: HoverGains | None = None) -> None:
        self._P = np.ascontiguousarray(PlantParams.from_vehicle(vehicle).vector)
        self._gains = (gains if gains is not None else HoverGains()).vector()
        self._x = np.zeros((1, NX))
        self._landed = np.zeros(1, dtype=np.bool_)
        self._ref = np.zeros((1, 7))
        self._out = np.zeros((1, NC))
        self._att = np.zeros((1, 3))

    def update(self, t_s: float, state: DroneStateCore, reference: ReferencePoint) -> ControlCommand:
        """Command for this control step."""
        del t_s
        x = self._x
        x[0, 0:3] = state.position_m
        x[0, 3:6] = state.velocity_mps
        x[0, 6:9] = state.attitude_rad
        x[0, 9:12] = state.body_rate_radps
        x[0, 12] = state.tank_l
        self._landed[0] = state.landed
        self._ref[0, 0:3] = reference.position_m
        self._ref[0, 3:6] = reference.velocity_mps
        self._ref[0, 6] = reference.yaw_rad
        kernels.hover_track(x, self._landed, self._ref, self._gains, self._P, self._out, self._att)
        thrust = float(self._out[0, 0])
        att = self._att[0].copy()
        c_r, s_r, c_p, s_p = np.cos(att[0]), np.sin(att[0]), np.cos(att[1]), np.sin(att[1])
        c_y, s_y = np.cos(att[2]), np.sin(att[2])
        b3 = np.array([c_y * s_p * c_r + s_y * s_r, s_y * s_p * c_r - c_y * s_r, c_p * c_r])
        return ControlCommand(
            thrust_world_n=thrust * b3, collective_thrust_n=thrust, moment_body_nm=self._out[0, 1:4].copy(),
            attitude_setpoint_rad=att, spray=bool(reference.spray) and not state.landed,
        )

    def reset(self) -> None:
        """Stateless: nothing to forget."""

"""Offline closed loop: controller runtimes + the agri_sim fleet stepper, no ROS.

Used by the tracking benchmark and the closed-loop tests. Each control step ``k``
the sim's state k goes to every drone's :class:`ControllerRuntime` (exactly as the
nodes do in lockstep), and the commands advance the sim to k + 1.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from agri_common.trajectory import Trajectory
from agri_common.types import BoolArray, ControlCommand, Controller, DroneStateCore, FloatArray, UInt8Array
from agri_common.vehicle import VehicleParams
from agri_sim.disturbance import DisturbanceConfig
from agri_sim.fleet import FleetSim
from agri_smc_controller.runtime import ControllerRuntime

StepHook = Callable[[int, FleetSim], None]


@dataclass(frozen=True)
class ClosedLoopLog:
    """Time series of a closed-loop run, sampled at every control step k.

    Attributes:
        t_s: (N,) sim time of state k (s).
        position_m: (N, n, 3) ENU positions (m).
        reference_m: (N, n, 3) reference positions the controllers tracked (m); NaN without one.
        phase: (N, n) reference phase (``Phase`` values).
        thrust_n: (N, n) commanded collective thrust (N).
        moment_nm: (N, n, 3) commanded body moments (N m).
        mass_kg: (N, n) mass (kg).
        landed: (N, n) on the ground.
        lyapunov: (N, n, 2) (V1, V2) when the controller reports them, else NaN.
    """

    t_s: FloatArray
    position_m: FloatArray
    reference_m: FloatArray
    phase: UInt8Array
    thrust_n: FloatArray
    moment_nm: FloatArray
    mass_kg: FloatArray
    landed: BoolArray
    lyapunov: FloatArray

    @property
    def error_m(self) -> FloatArray:
        """(N, n) distance between position and reference (m)."""
        return np.asarray(np.linalg.norm(self.position_m - self.reference_m, axis=-1))


def fleet_at_references(refs: Sequence[Trajectory], make: Callable[[], Controller], vehicle: VehicleParams,
                        disturbance: DisturbanceConfig) -> tuple[FleetSim, list[ControllerRuntime]]:
    """A fleet sim with each drone at its reference's first position and yaw, and one runtime per
    drone holding its reference with a fresh controller from ``make``."""
    homes = np.array([r.position_m[0] for r in refs])
    sim = FleetSim(vehicle, disturbance, len(refs), homes, initial_yaw_rad=np.array([r.yaw_rad[0] for r in refs]))
    runtimes = []
    for i, ref in enumerate(refs):
        rt = ControllerRuntime(i, make())
        rt.set_reference(ref)
        runtimes.append(rt)
    return sim, runtimes


def run_closed_loop(sim: FleetSim, runtimes: Sequence[ControllerRuntime], n_steps: int,
                    before_step: StepHook | None = None) -> ClosedLoopLog:
    """Run ``n_steps`` lockstep control steps; ``before_step(k, sim)`` may perturb the sim."""
    n = sim.n
    if len(runtimes) != n:
        raise ValueError(f"{len(runtimes)} runtimes for {n} drones")
    t = np.empty(n_steps)
    pos = np.empty((n_steps, n, 3))
    ref = np.full((n_steps, n, 3), np.nan)
    phase = np.zeros((n_steps, n), dtype=np.uint8)
    thrust = np.zeros((n_steps, n))
    moment = np.zeros((n_steps, n, 3))
    mass = np.empty((n_steps, n))
    landed = np.zeros((n_steps, n), dtype=np.bool_)
    lyap = np.full((n_steps, n, 2), np.nan)
    for k in range(n_steps):
        if before_step is not None:
            before_step(k, sim)
        t_s = sim.t_s
        states: list[DroneStateCore] = sim.states()
        commands: list[ControlCommand | None] = []
        t[k] = t_s
        for i, (rt, st) in enumerate(zip(runtimes, states, strict=True)):
            cmd = rt.on_state(sim.step_index, t_s, st)
            commands.append(cmd)
            pos[k, i] = st.position_m
            mass[k, i] = st.mass_kg
            landed[k, i] = st.landed
            tracked = rt.tracked
            if tracked is not None:
                ref[k, i] = tracked.position_m
                phase[k, i] = int(tracked.phase)
            if cmd is not None:
                thrust[k, i] = cmd.collective_thrust_n
                moment[k, i] = cmd.moment_body_nm
            v = getattr(rt.controller, "lyapunov", None)
            if v is not None:
                lyap[k, i] = v
        sim.step(commands)
    return ClosedLoopLog(t_s=t, position_m=pos, reference_m=ref, phase=phase, thrust_n=thrust, moment_nm=moment,
                         mass_kg=mass, landed=landed, lyapunov=lyap)

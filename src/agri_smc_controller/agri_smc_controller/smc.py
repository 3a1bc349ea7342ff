"""The cascaded sliding-mode controller behind the Controller interface.

``SmcController.update(t_s, state, reference) -> ControlCommand`` runs the
translational law, extracts the attitude set-points given the path yaw, differences
them at the control rate, and runs the attitude law (see :mod:`.smc_laws`). The mass
and inertia follow the state (payload depletion): m = state.mass_kg, J from the
vehicle parameters and ``state.tank_l``.
"""

from __future__ import annotations

import numpy as np

from agri_common.types import ControlCommand, DroneStateCore, FloatArray, ReferencePoint
from agri_smc_controller import smc_laws as laws
from agri_smc_controller.config import ControllerLimits, FeedForward, SmcConfig, Switching


def command_from_output(out: FloatArray, spray: bool) -> ControlCommand:
    """The ControlCommand held in a kernel output vector (layout ``smc_laws.O_*``, shared by the PID)."""
    return ControlCommand(
        thrust_world_n=out[laws.O_THRUST:laws.O_THRUST + 3], collective_thrust_n=float(out[laws.O_COLLECTIVE]),
        moment_body_nm=out[laws.O_MOMENT:laws.O_MOMENT + 3],
        attitude_setpoint_rad=out[laws.O_ATT_SP:laws.O_ATT_SP + 3], spray=spray, hold=False,
    )


def pack_limits(limits: ControllerLimits, prm: FloatArray) -> None:
    """Write the actuator and attitude limits into a packed SMC parameter vector."""
    prm[laws.P_MAX_THRUST] = limits.max_thrust_n
    prm[laws.P_MIN_THRUST] = limits.min_thrust_n
    prm[laws.P_MAX_TILT] = limits.max_tilt_rad
    prm[laws.P_MIN_COS] = limits.min_cos_pitch
    prm[laws.P_MIN_AZ] = limits.min_vertical_accel_mps2
    prm[laws.P_MAX_MOMENT:laws.P_MAX_MOMENT + 3] = limits.max_moment_nm


def pack_smc_params(config: SmcConfig) -> FloatArray:
    """The configuration as the kernels' packed float64 vector (layout ``smc_laws.P_*``)."""
    g = config.gains
    prm = np.zeros(laws.N_PARAMS)
    prm[laws.P_C1], prm[laws.P_K1], prm[laws.P_K2] = g.c1, g.k1, g.k2
    prm[laws.P_ETA1], prm[laws.P_DV] = g.eta1_mps2, g.d_v_mps2
    prm[laws.P_C2], prm[laws.P_K3], prm[laws.P_K4] = g.c2, g.k3, g.k4
    prm[laws.P_ETA2], prm[laws.P_DW] = g.eta2_radps2, g.d_omega_radps2
    prm[laws.P_PHI1], prm[laws.P_PHI2] = g.phi1_mps, g.phi2_radps
    prm[laws.P_USE_SAT] = 1.0 if config.switching is Switching.SAT else 0.0
    prm[laws.P_EPS] = g.eps
    pack_limits(config.limits, prm)
    prm[laws.P_DT] = 1.0 / config.control_rate_hz
    prm[laws.P_FILTER] = config.setpoint_filter_s
    prm[laws.P_VMAX] = config.gains.approach_speed_mps
    prm[laws.P_REF_FILTER] = config.reference_filter_s
    prm[laws.P_DIST_FILTER] = config.disturbance_filter_s
    prm[laws.P_MODEL_FF] = 1.0 if config.feedforward is FeedForward.MODEL else 0.0
    prm.setflags(write=False)
    return prm


class SmcController:
    """Translational + attitude SMC of one drone (the paper's §3)."""

    def __init__(self, config: SmcConfig | None = None) -> None:
        self.config = SmcConfig() if config is None else config
        self._prm = pack_smc_params(self.config)
        self._mem = np.zeros(laws.MEM_SIZE)
        self._out = np.zeros(laws.N_OUT)
        self._vehicle = self.config.vehicle
        self._tank_l = self._vehicle.initial_tank_l
        self._inertia = self._vehicle.inertia_kgm2(self._tank_l)

    def reset(self) -> None:
        """Forget the previous attitude set-points (their derivatives restart at zero)."""
        self._mem[:] = 0.0

    @property
    def lyapunov(self) -> tuple[float, float]:
        """(V1, V2) of the last update."""
        return float(self._out[laws.O_V1]), float(self._out[laws.O_V2])

    def update(self, t_s: float, state: DroneStateCore, reference: ReferencePoint) -> ControlCommand:
        """Command for the state at ``t_s`` (s) tracking ``reference``."""
        out = np.empty(laws.N_OUT)
        if state.tank_l != self._tank_l:  # J follows the liquid left (payload depletion)
            self._tank_l = state.tank_l
            self._inertia = self._vehicle.inertia_kgm2(state.tank_l)
        laws.smc_update(
            float(t_s), state.position_m, state.velocity_mps, state.attitude_rad, state.body_rate_radps,
            float(state.mass_kg), self._inertia, reference.position_m,
            reference.velocity_mps, reference.acceleration_mps2, float(reference.yaw_rad),
            float(reference.yaw_rate_radps), self._prm, self._mem, out,
        )
        self._out = out
        return command_from_output(out, bool(reference.spray))

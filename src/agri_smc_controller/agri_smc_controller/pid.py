"""The cascaded PID baseline behind the Controller interface (see :mod:`.pid_laws`)."""

from __future__ import annotations

import numpy as np

from agri_common.types import ControlCommand, DroneStateCore, FloatArray, ReferencePoint
from agri_smc_controller import pid_laws as laws
from agri_smc_controller.config import PidConfig
from agri_smc_controller.smc import command_from_output


def pack_pid_params(config: PidConfig) -> FloatArray:
    """The configuration as the kernel's packed float64 vector (layout ``pid_laws.Q_*``)."""
    g, lim = config.gains, config.limits
    prm = np.zeros(laws.N_PID_PARAMS)
    prm[laws.Q_KP_XY], prm[laws.Q_KD_XY], prm[laws.Q_KI_XY] = g.kp_xy, g.kd_xy, g.ki_xy
    prm[laws.Q_KP_Z], prm[laws.Q_KD_Z], prm[laws.Q_KI_Z] = g.kp_z, g.kd_z, g.ki_z
    prm[laws.Q_ILIM] = g.integral_limit_m_s
    prm[laws.Q_KP_ATT], prm[laws.Q_KP_RATE], prm[laws.Q_KI_RATE] = g.kp_att, g.kp_rate, g.ki_rate
    prm[laws.Q_KP_YAW], prm[laws.Q_KP_YAW_RATE], prm[laws.Q_RILIM] = g.kp_yaw, g.kp_yaw_rate, g.rate_integral_limit_rad
    prm[laws.Q_MAX_THRUST], prm[laws.Q_MIN_THRUST] = lim.max_thrust_n, lim.min_thrust_n
    prm[laws.Q_MAX_TILT], prm[laws.Q_MIN_AZ] = lim.max_tilt_rad, lim.min_vertical_accel_mps2
    prm[laws.Q_MAX_MOMENT:laws.Q_MAX_MOMENT + 3] = lim.max_moment_nm
    prm[laws.Q_DT] = 1.0 / config.control_rate_hz
    prm.setflags(write=False)
    return prm


class PidController:
    """Cascaded PID tracker of one drone (position -> attitude -> body rate)."""

    def __init__(self, config: PidConfig | None = None) -> None:
        self.config = PidConfig() if config is None else config
        self._prm = pack_pid_params(self.config)
        self._mem = np.zeros(laws.PID_MEM_SIZE)
        self._vehicle = self.config.vehicle

    def reset(self) -> None:
        """Clear the integrators and the set-point history."""
        self._mem[:] = 0.0

    def update(self, t_s: float, state: DroneStateCore, reference: ReferencePoint) -> ControlCommand:
        """Command for the state at ``t_s`` (s) tracking ``reference``."""
        out = np.empty(laws.N_PID_OUT)
        laws.pid_update(
            float(t_s), state.position_m, state.velocity_mps, state.attitude_rad, state.body_rate_radps,
            float(state.mass_kg), self._vehicle.inertia_kgm2(state.tank_l), reference.position_m,
            reference.velocity_mps, reference.acceleration_mps2, float(reference.yaw_rad),
            self._prm, self._mem, out,
        )
        return command_from_output(out, bool(reference.spray))

"""Cascaded PID baseline kernel (stand-in for the paper's ADAT tracker).

Position loop (ENU): a = a_ref + G + kp e_p + kd e_v + ki int(e_p), e_p = p_d - p,
e_v = v_d - v (reference velocity and acceleration feed-forward, anti-windup clamp).
The same thrust/tilt extraction as the SMC (:func:`.kernels.thrust_and_attitude`).
Angle loop: Euler-rate set-point kp_att (Theta_d - Theta) (yaw: kp_yaw), plus the
differenced set-point rate as feed-forward, mapped to body rates by W^-1.
Rate loop: angular acceleration kp_rate (w_d - w) + ki_rate int(w_d - w) (yaw:
kp_yaw_rate), torque J alpha + w x J w, clipped to the moment limits.
"""

# ruff: noqa: PLR0917  (numba kernels take positional arguments only)

from __future__ import annotations

import numpy as np

from agri_common.jit import jit
from agri_common.types import GRAVITY_MPS2, FloatArray
from agri_smc_controller.kernels import (
    clip_moment,
    differentiate_setpoint,
    euler_rate_matrix_inv,
    thrust_and_attitude,
    wrap_angle,
)
from agri_smc_controller.smc_laws import O_ATT_SP, O_COLLECTIVE, O_MOMENT, O_THRUST

Q_KP_XY, Q_KD_XY, Q_KI_XY, Q_KP_Z, Q_KD_Z, Q_KI_Z, Q_ILIM = 0, 1, 2, 3, 4, 5, 6
Q_KP_ATT, Q_KP_RATE, Q_KI_RATE, Q_KP_YAW, Q_KP_YAW_RATE, Q_RILIM = 7, 8, 9, 10, 11, 12
Q_MAX_THRUST, Q_MIN_THRUST, Q_MAX_TILT, Q_MIN_AZ = 13, 14, 15, 16
Q_MAX_MOMENT = 17  # 17, 18, 19
Q_DT = 20
N_PID_PARAMS = 21

# mem: [0:8] set-point differencing, [8:11] position integral, [11:14] rate integral, [14] prev t
PID_MEM_SIZE = 15

N_PID_OUT = 10
"""Output layout: the first entries of smc_laws.O_* (thrust 0:3, collective 3, set-point 4:7, moment 7:10)."""


@jit
def pid_update(t_s: float, pos: FloatArray, vel: FloatArray, att: FloatArray, rate: FloatArray, mass_kg: float,
               inertia: FloatArray, pos_d: FloatArray, vel_d: FloatArray, acc_d: FloatArray, yaw_d: float,
               prm: FloatArray, mem: FloatArray, out: FloatArray) -> None:
    """One step of the cascaded PID; writes thrust, collective, set-point, moment into ``out``."""
    dt = t_s - mem[14]
    if not (dt > 0.0 and mem[7] >= 1.0):
        dt = prm[Q_DT]
    mem[14] = t_s
    a = np.empty(3)
    for i in range(3):
        kp = prm[Q_KP_Z] if i == 2 else prm[Q_KP_XY]
        kd = prm[Q_KD_Z] if i == 2 else prm[Q_KD_XY]
        ki = prm[Q_KI_Z] if i == 2 else prm[Q_KI_XY]
        ep = pos_d[i] - pos[i]
        mem[8 + i] = min(max(mem[8 + i] + ep * dt, -prm[Q_ILIM]), prm[Q_ILIM])
        a[i] = acc_d[i] + kp * ep + kd * (vel_d[i] - vel[i]) + ki * mem[8 + i]
    a[2] += GRAVITY_MPS2
    sp = np.empty(7)
    thrust_and_attitude(a, yaw_d, mass_kg, prm[Q_MAX_THRUST], prm[Q_MIN_THRUST], prm[Q_MAX_TILT],
                        prm[Q_MIN_AZ], sp)
    att_d = sp[4:7]
    att_d_dot = np.empty(3)
    att_d_ddot = np.empty(3)
    differentiate_setpoint(att_d, t_s, mem, prm[Q_DT], 0.0, att_d_dot, att_d_ddot)
    eul_rate_d = np.empty(3)
    for i in range(3):
        kp = prm[Q_KP_YAW] if i == 2 else prm[Q_KP_ATT]
        eul_rate_d[i] = kp * wrap_angle(att_d[i] - att[i]) + att_d_dot[i]
    w_d = euler_rate_matrix_inv(att[0], att[1]) @ eul_rate_d
    tau = np.empty(3)
    for i in range(3):
        kp = prm[Q_KP_YAW_RATE] if i == 2 else prm[Q_KP_RATE]
        er = w_d[i] - rate[i]
        mem[11 + i] = min(max(mem[11 + i] + er * dt, -prm[Q_RILIM]), prm[Q_RILIM])
        tau[i] = inertia[i] * (kp * er + prm[Q_KI_RATE] * mem[11 + i])
    tau[0] += rate[1] * inertia[2] * rate[2] - rate[2] * inertia[1] * rate[1]
    tau[1] += rate[2] * inertia[0] * rate[0] - rate[0] * inertia[2] * rate[2]
    tau[2] += rate[0] * inertia[1] * rate[1] - rate[1] * inertia[0] * rate[0]
    clip_moment(tau, prm[Q_MAX_MOMENT:Q_MAX_MOMENT + 3])
    for i in range(3):
        out[O_THRUST + i] = sp[i]
        out[O_ATT_SP + i] = sp[4 + i]
        out[O_MOMENT + i] = tau[i]
    out[O_COLLECTIVE] = sp[3]

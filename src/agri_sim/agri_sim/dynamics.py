"""The paper's quadrotor model (§1.1, as ``shared/paper/NOTES.md`` reads it), for a
fleet, in pure numpy. This is the *reference* implementation: the fast numba
kernels in :mod:`agri_sim.kernels` implement exactly the same equations and the
tests check that the two agree to 1e-12.

Per drone, in the ENU world frame and the FLU body frame::

    p_dot     = v
    v_dot     = -G + (T / m) b3(Theta) + F_drag / m + d_v
    Theta_dot = W(Theta) omega
    omega_dot = J^-1 (-omega x J omega) + J^-1 M + d_omega
    tank_dot  = -flow   while the valve is open and liquid is left

with G = (0, 0, g), b3 the body +z axis in the world frame (ZYX Euler roll phi,
pitch theta, yaw psi), T the collective thrust along body +z, M = J Gamma the
applied body torque (NOTES §3.2), m = dry + rho * tank and J = diag(J_dry + rho *
tank * J_tank) following the tank (``VehicleParams.inertia_kgm2``). J changes
slowly with the spray; the -J^-1 J_dot omega term is left out (the liquid leaves
at the centre of gravity carrying its own angular momentum).

Quadratic drag relative to the air: F_drag = -c ⊙ v_rel |v_rel| with
v_rel = v - wind and c = ``drag_coeff_n_per_mps2`` per world axis.

Optional first-order motor lag (``motor_time_constant_s`` = tau > 0): the applied
thrust and torque are states that follow the command, T_dot = (T_cmd - T) / tau
(same for M). With tau = 0 the command applies directly and those states copy it.

State layout, ``x`` shaped (n, NX) (float64, one row per drone):
    X_POS 0:3 position (m), X_VEL 3:6 velocity (m/s), X_ATT 6:9 roll/pitch/yaw (rad),
    X_RATE 9:12 body rates p, q, r (rad/s), X_TANK 12 liquid (L),
    X_THRUST 13 applied thrust (N), X_MOMENT 14:17 applied torque (N m).
Input layout, ``u`` shaped (n, NU), held constant over one integration substep:
    U_THRUST 0 thrust command (N, saturated), U_MOMENT 1:4 torque command (N m,
    saturated), U_SPRAY 4 valve (0 or 1), U_WIND 5:8 wind (m/s, ENU),
    U_DV 8:11 translational disturbance (m/s^2), U_DW 11:14 rotational (rad/s^2).
Command layout (what a controller sets), ``cmd`` shaped (n, NC):
    C_THRUST 0, C_MOMENT 1:4, C_SPRAY 4.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agri_common.types import GRAVITY_MPS2, FloatArray
from agri_common.vehicle import VehicleParams
from agri_sim.errors import SimConfigError

X_POS = slice(0, 3)
X_VEL = slice(3, 6)
X_ATT = slice(6, 9)
X_RATE = slice(9, 12)
X_TANK = 12
X_THRUST = 13
X_MOMENT = slice(14, 17)
NX = 17

U_THRUST = 0
U_MOMENT = slice(1, 4)
U_SPRAY = 4
U_WIND = slice(5, 8)
U_DV = slice(8, 11)
U_DW = slice(11, 14)
NU = 14

C_THRUST = 0
C_MOMENT = slice(1, 4)
C_SPRAY = 4
NC = 5

# Indices into the packed parameter vector (PlantParams.vector).
P_DRY_MASS = 0
P_RHO = 1
P_JDRY = slice(2, 5)
P_JTANK = slice(5, 8)
P_DRAG = slice(8, 11)
P_FLOW_LPS = 11
P_TAU = 12
P_G = 13
P_TMIN = 14
P_TMAX = 15
P_MMAX = slice(16, 19)
P_TOUCHDOWN_MPS = 19
NP = 20

COS_THETA_MIN = 1e-6
"""Guard of W(Theta) at pitch = +-90 deg (NOTES §3.2)."""


@dataclass(frozen=True)
class PlantParams:
    """The numbers the dynamics need, packed once into a float64 vector for the kernels.

    Attributes:
        vector: (NP,) packed parameters (see the P_* indices).
    """

    vector: FloatArray

    @classmethod
    def from_vehicle(
        cls, vehicle: VehicleParams, drag_enabled: bool = True, touchdown_speed_mps: float = 1.0,
        gravity_mps2: float = GRAVITY_MPS2,
    ) -> PlantParams:
        """Pack ``vehicle``; ``drag_enabled=False`` zeroes the drag coefficients.

        ``touchdown_speed_mps``: ground contact at or below this speed is a landing.
        """
        if not touchdown_speed_mps > 0.0:
            raise SimConfigError(f"touchdown_speed_mps={touchdown_speed_mps!r} must be > 0")
        if not gravity_mps2 >= 0.0:
            raise SimConfigError(f"gravity_mps2={gravity_mps2!r} must be >= 0")
        v = np.zeros(NP)
        v[P_DRY_MASS] = vehicle.dry_mass_kg
        v[P_RHO] = vehicle.liquid_density_kg_per_l
        v[P_JDRY] = vehicle.inertia_dry_kgm2
        v[P_JTANK] = vehicle.tank_inertia_per_kg_m2
        v[P_DRAG] = vehicle.drag_coeff_n_per_mps2 if drag_enabled else (0.0, 0.0, 0.0)
        v[P_FLOW_LPS] = vehicle.spray_flow_l_per_min / 60.0
        v[P_TAU] = vehicle.motor_time_constant_s
        v[P_G] = gravity_mps2
        v[P_TMIN] = vehicle.min_thrust_n
        v[P_TMAX] = vehicle.max_thrust_n
        v[P_MMAX] = vehicle.max_moment_nm
        v[P_TOUCHDOWN_MPS] = touchdown_speed_mps
        v.setflags(write=False)
        return cls(vector=v)


def body_z_world(att: FloatArray) -> FloatArray:
    """Body +z axis in the world frame for (n, 3) ZYX Euler angles; returns (n, 3)."""
    phi, theta, psi = att[:, 0], att[:, 1], att[:, 2]
    cphi, sphi, cth, sth = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta)
    cpsi, spsi = np.cos(psi), np.sin(psi)
    return np.stack(
        [cpsi * sth * cphi + spsi * sphi, spsi * sth * cphi - cpsi * sphi, cth * cphi], axis=1
    )


def euler_rates(att: FloatArray, omega: FloatArray) -> FloatArray:
    """Theta_dot = W(Theta) omega for (n, 3) arrays (ZYX Euler, FLU body rates)."""
    phi, theta = att[:, 0], att[:, 1]
    cphi, sphi = np.cos(phi), np.sin(phi)
    cth = np.cos(theta)
    cth = np.where(np.abs(cth) < COS_THETA_MIN, np.copysign(COS_THETA_MIN, cth), cth)
    tth = np.sin(theta) / cth
    p, q, r = omega[:, 0], omega[:, 1], omega[:, 2]
    return np.stack(
        [p + sphi * tth * q + cphi * tth * r, cphi * q - sphi * r, (sphi * q + cphi * r) / cth], axis=1
    )


def mass_and_inertia(tank_l: FloatArray, params: PlantParams) -> tuple[FloatArray, FloatArray]:
    """Mass (n,) (kg) and inertia diagonal (n, 3) (kg m^2) for the liquid left (n,) (L)."""
    P = params.vector
    liquid_kg = np.maximum(tank_l, 0.0) * P[P_RHO]
    return P[P_DRY_MASS] + liquid_kg, P[P_JDRY][None, :] + liquid_kg[:, None] * P[P_JTANK][None, :]


def dynamics(t_s: float, x: FloatArray, u: FloatArray, params: PlantParams) -> FloatArray:
    """x_dot = f(t, x, u, params) for the whole fleet: (n, NX), (n, NU) -> (n, NX).

    ``u`` must already be saturated (see :func:`saturate`). Time-invariant: ``t_s``
    is accepted for the common ``f(t, x, u, params)`` signature.
    """
    del t_s
    P = params.vector
    xd = np.zeros_like(x)
    mass, J = mass_and_inertia(x[:, X_TANK], params)
    tau = P[P_TAU]
    if tau > 0.0:
        thrust = x[:, X_THRUST]
        moment = x[:, X_MOMENT]
        xd[:, X_THRUST] = (u[:, U_THRUST] - thrust) / tau
        xd[:, X_MOMENT] = (u[:, U_MOMENT] - moment) / tau
    else:
        thrust = u[:, U_THRUST]
        moment = u[:, U_MOMENT]
    v = x[:, X_VEL]
    vrel = v - u[:, U_WIND]
    speed = np.sqrt(np.sum(vrel * vrel, axis=1))
    drag = -P[P_DRAG][None, :] * vrel * speed[:, None]
    acc = (thrust / mass)[:, None] * body_z_world(x[:, X_ATT]) + drag / mass[:, None] + u[:, U_DV]
    acc[:, 2] -= P[P_G]
    xd[:, X_POS] = v
    xd[:, X_VEL] = acc
    xd[:, X_ATT] = euler_rates(x[:, X_ATT], x[:, X_RATE])
    w = x[:, X_RATE]
    xd[:, X_RATE] = (-np.cross(w, J * w) + moment) / J + u[:, U_DW]
    flowing = (u[:, U_SPRAY] > 0.5) & (x[:, X_TANK] > 0.0)
    xd[:, X_TANK] = np.where(flowing, -P[P_FLOW_LPS], 0.0)
    return xd


def saturate(cmd: FloatArray, params: PlantParams) -> FloatArray:
    """Clip (n, NC) commands to the thrust and moment limits; valve to 0/1."""
    P = params.vector
    out = np.empty_like(cmd)
    out[:, C_THRUST] = np.clip(cmd[:, C_THRUST], P[P_TMIN], P[P_TMAX])
    out[:, C_MOMENT] = np.clip(cmd[:, C_MOMENT], -P[P_MMAX][None, :], P[P_MMAX][None, :])
    out[:, C_SPRAY] = np.where(cmd[:, C_SPRAY] > 0.5, 1.0, 0.0)
    return out


def wrap_angle(a: FloatArray) -> FloatArray:
    """Wrap angles to [-pi, pi)."""
    return (a + np.pi) % (2.0 * np.pi) - np.pi

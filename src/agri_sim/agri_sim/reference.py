"""Pure-numpy reference of one control period, the same maths as
:func:`agri_sim.kernels.advance` (RK4 on :func:`agri_sim.dynamics.dynamics`, wind
from :func:`agri_sim.disturbance.gust_wind`, the same ground rules). Slow
(numpy per-op overhead); kept so the tests can check the kernel to 1e-12.
"""

from __future__ import annotations

import numpy as np

from agri_common.types import BoolArray, FloatArray
from agri_sim.disturbance import gust_wind
from agri_sim.dynamics import (
    NU,
    P_G,
    P_TAU,
    P_TOUCHDOWN_MPS,
    U_DV,
    U_DW,
    U_MOMENT,
    U_SPRAY,
    U_THRUST,
    U_WIND,
    X_TANK,
    X_THRUST,
    PlantParams,
    dynamics,
    mass_and_inertia,
    saturate,
    wrap_angle,
)

_ZEROED = [3, 4, 5, 6, 7, 9, 10, 11]


def rk4_step(t_s: float, x: FloatArray, u: FloatArray, dt_s: float, params: PlantParams) -> FloatArray:
    """One classical RK4 step of :func:`dynamics` with ``u`` held; returns the new (n, NX)."""
    k1 = dynamics(t_s, x, u, params)
    k2 = dynamics(t_s + 0.5 * dt_s, x + 0.5 * dt_s * k1, u, params)
    k3 = dynamics(t_s + 0.5 * dt_s, x + 0.5 * dt_s * k2, u, params)
    k4 = dynamics(t_s + dt_s, x + dt_s * k3, u, params)
    return x + dt_s / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def advance_reference(  # noqa: PLR0917 - mirrors the kernel's signature
    x: FloatArray, landed: BoolArray, cmd: FloatArray, gust: FloatArray, steady: FloatArray, turb: FloatArray,
    noise: FloatArray, t0_s: float, dt_s: float, n_sub: int, params: PlantParams, contact_mps: FloatArray,
) -> None:
    """Same contract as :func:`agri_sim.kernels.advance` (arrays updated in place; no work buffer)."""
    P = params.vector
    sat = saturate(cmd, params)
    u = np.zeros((x.shape[0], NU))
    u[:, U_THRUST] = sat[:, 0]
    u[:, U_MOMENT] = sat[:, 1:4]
    u[:, U_SPRAY] = sat[:, 4]
    u[:, U_DV] = noise[:, 0:3]
    u[:, U_DW] = noise[:, 3:6]
    for j in range(n_sub):
        t = t0_s + j * dt_s
        u[:, U_WIND] = gust_wind(t, gust, steady) + turb[j].T
        thrust = x[:, X_THRUST] if P[P_TAU] > 0.0 else u[:, U_THRUST]
        mass, _ = mass_and_inertia(x[:, X_TANK], params)
        landed &= ~(thrust > mass * P[P_G])
        new = rk4_step(t, x, u, dt_s, params)
        if P[P_TAU] <= 0.0:
            new[:, X_THRUST:] = u[:, 0:4]
        new[:, X_TANK] = np.maximum(new[:, X_TANK], 0.0)
        keep = landed.copy()
        for col in (0, 1, 2, 8):
            new[keep, col] = x[keep, col]
        for col in _ZEROED:
            new[keep, col] = 0.0
        below = ~keep & (new[:, 2] < 0.0)
        speed = np.sqrt(np.sum(new[:, 3:6] ** 2, axis=1))
        new[below, 2] = 0.0
        touch = below & (speed <= P[P_TOUCHDOWN_MPS])
        hard = below & ~touch
        for col in _ZEROED:
            new[touch, col] = 0.0
        landed |= touch
        contact_mps[hard] = np.maximum(contact_mps[hard], speed[hard])
        new[hard, 5] = np.maximum(new[hard, 5], 0.0)
        x[:] = new
    x[:, 8] = wrap_angle(x[:, 8])

"""numba kernels of the fleet dynamics: one call advances every drone by one control
period (``n_sub`` RK4 substeps with the command held), ground contact included.

The equations, layouts and ground rules are those of :mod:`agri_sim.dynamics` and
:mod:`agri_sim.reference` (the pure-numpy reference); the tests check that both
agree to 1e-12. Compiled with ``@njit``: the first call in a fresh
checkout compiles (about 5 s for this module) and writes the machine code to
``__pycache__``; later processes load it in well under a second.
:class:`agri_sim.fleet.FleetSim` calls the kernels once at construction so no
step pays that cost.

Ground (per substep, after RK4):
- a drone below z = 0 is put back on z = 0; if its speed is at most the
  touchdown speed it is *landed* (velocity, body rates, roll and pitch zeroed),
  else its downward velocity is cancelled and the contact speed recorded;
- a landed drone stays put (position, yaw; the tank and motor states still
  evolve) until its applied thrust exceeds its weight, then it lifts off.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TypeVar, cast

import numpy as np
from numba import njit as _numba_njit

from agri_common.types import FloatArray

TWO_PI = 2.0 * math.pi

_F = TypeVar("_F", bound=Callable[..., object])
_FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}
"""LLVM fast-math flags without 'nnan'/'ninf': inf gust starts and NaN checks stay exact."""


def njit(fn: _F) -> _F:
    """``numba.njit(cache=True)`` (fast-math without nnan/ninf, numpy error model), typed for mypy."""
    return cast(_F, _numba_njit(cache=True, fastmath=_FASTMATH, error_model="numpy")(fn))


@njit
def _deriv(x: FloatArray, u: FloatArray, P: FloatArray, xd: FloatArray) -> None:  # pragma: no cover - numba
    tank = max(x[12], 0.0)
    liquid = tank * P[1]
    m = P[0] + liquid
    j0 = P[2] + liquid * P[5]
    j1 = P[3] + liquid * P[6]
    j2 = P[4] + liquid * P[7]
    tau = P[12]
    if tau > 0.0:
        thrust = x[13]
        m0, m1, m2 = x[14], x[15], x[16]
        xd[13] = (u[0] - thrust) / tau
        xd[14] = (u[1] - m0) / tau
        xd[15] = (u[2] - m1) / tau
        xd[16] = (u[3] - m2) / tau
    else:
        thrust = u[0]
        m0, m1, m2 = u[1], u[2], u[3]
        xd[13] = 0.0
        xd[14] = 0.0
        xd[15] = 0.0
        xd[16] = 0.0
    phi, theta, psi = x[6], x[7], x[8]
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    b0 = cpsi * sth * cphi + spsi * sphi
    b1 = spsi * sth * cphi - cpsi * sphi
    b2 = cth * cphi
    vx, vy, vz = x[3], x[4], x[5]
    rx, ry, rz = vx - u[5], vy - u[6], vz - u[7]
    speed = math.sqrt(rx * rx + ry * ry + rz * rz)
    a = thrust / m
    xd[0] = vx
    xd[1] = vy
    xd[2] = vz
    xd[3] = a * b0 + (-P[8] * rx * speed) / m + u[8]
    xd[4] = a * b1 + (-P[9] * ry * speed) / m + u[9]
    xd[5] = a * b2 + (-P[10] * rz * speed) / m + u[10] - P[13]
    if abs(cth) < 1e-6:
        cth = math.copysign(1e-6, cth)
    tth = sth / cth
    p, q, r = x[9], x[10], x[11]
    xd[6] = p + sphi * tth * q + cphi * tth * r
    xd[7] = cphi * q - sphi * r
    xd[8] = (sphi * q + cphi * r) / cth
    h0, h1, h2 = j0 * p, j1 * q, j2 * r
    xd[9] = (-(q * h2 - r * h1) + m0) / j0 + u[11]
    xd[10] = (-(r * h0 - p * h2) + m1) / j1 + u[12]
    xd[11] = (-(p * h1 - q * h0) + m2) / j2 + u[13]
    xd[12] = -P[11] if (u[4] > 0.5 and x[12] > 0.0) else 0.0


@njit
def advance(  # noqa: PLR0917 - numba kernels take positional arrays
    x: FloatArray, landed: np.ndarray, cmd: FloatArray, gust: FloatArray, steady: FloatArray,
    noise: FloatArray, t0_s: float, dt_s: float, n_sub: int, P: FloatArray, contact_mps: FloatArray,
) -> int:  # pragma: no cover - numba
    """Advance ``x`` (n, 17) in place by ``n_sub`` RK4 substeps of ``dt_s`` from ``t0_s``.

    Returns -1 (and changes nothing) when a command row holds NaN or inf, else 0.

    ``cmd`` (n, 5) is held (saturated here), ``gust`` (n, 5) the current gusts,
    ``steady`` (3,) the steady wind, ``noise`` (n, 6) [d_v, d_omega] of this period,
    ``landed`` (n,) bool and ``contact_mps`` (n,) (largest non-landing contact
    speed) are updated in place.
    """
    n = x.shape[0]
    nx = x.shape[1]
    for i in range(n):
        for a in range(cmd.shape[1]):
            if not math.isfinite(cmd[i, a]):
                return -1
    u = np.empty(14)
    k1 = np.empty(nx)
    k2 = np.empty(nx)
    k3 = np.empty(nx)
    k4 = np.empty(nx)
    xs = np.empty(nx)
    xi = np.empty(nx)
    half = 0.5 * dt_s
    sixth = dt_s / 6.0
    for i in range(n):
        u[0] = min(max(cmd[i, 0], P[14]), P[15])
        for a in range(3):
            u[1 + a] = min(max(cmd[i, 1 + a], -P[16 + a]), P[16 + a])
        u[4] = 1.0 if cmd[i, 4] > 0.5 else 0.0
        for a in range(6):
            u[8 + a] = noise[i, a]
        for a in range(nx):
            xi[a] = x[i, a]
        for j in range(n_sub):
            t = t0_s + j * dt_s
            shape = 0.0
            tau_g = (t - gust[i, 0]) / gust[i, 1]
            if tau_g >= 0.0 and tau_g < 1.0:
                shape = 0.5 * (1.0 - math.cos(TWO_PI * tau_g))
            for a in range(3):
                u[5 + a] = steady[a] + shape * gust[i, 2 + a]
            if landed[i]:
                thrust = xi[13] if P[12] > 0.0 else u[0]
                if thrust > (P[0] + max(xi[12], 0.0) * P[1]) * P[13]:
                    landed[i] = False
            px, py, pz, yaw = xi[0], xi[1], xi[2], xi[8]
            _deriv(xi, u, P, k1)
            for a in range(nx):
                xs[a] = xi[a] + half * k1[a]
            _deriv(xs, u, P, k2)
            for a in range(nx):
                xs[a] = xi[a] + half * k2[a]
            _deriv(xs, u, P, k3)
            for a in range(nx):
                xs[a] = xi[a] + dt_s * k3[a]
            _deriv(xs, u, P, k4)
            for a in range(nx):
                xi[a] = xi[a] + sixth * (k1[a] + 2.0 * k2[a] + 2.0 * k3[a] + k4[a])
            if P[12] <= 0.0:
                for a in range(4):
                    xi[13 + a] = u[a]
            xi[12] = max(xi[12], 0.0)
            if landed[i]:
                xi[0] = px
                xi[1] = py
                xi[2] = pz
                xi[8] = yaw
                for a in (3, 4, 5, 6, 7, 9, 10, 11):
                    xi[a] = 0.0
            elif xi[2] < 0.0:
                speed = math.sqrt(xi[3] * xi[3] + xi[4] * xi[4] + xi[5] * xi[5])
                xi[2] = 0.0
                if speed <= P[19]:
                    landed[i] = True
                    for a in (3, 4, 5, 6, 7, 9, 10, 11):
                        xi[a] = 0.0
                else:
                    contact_mps[i] = max(contact_mps[i], speed)
                    xi[5] = max(xi[5], 0.0)
        xi[8] = (xi[8] + math.pi) % TWO_PI - math.pi
        for a in range(nx):
            x[i, a] = xi[a]
    return 0


@njit
def hover_track(  # noqa: PLR0917 - numba kernels take positional arrays
    x: FloatArray, landed: np.ndarray, ref: FloatArray, gains: FloatArray, P: FloatArray, out: FloatArray,
    att_sp: FloatArray,
) -> None:  # pragma: no cover - numba
    """Simple cascaded PD hover-and-track law for every drone, into ``out`` (n, 5)
    (thrust, moments, valve) and ``att_sp`` (n, 3) (roll, pitch, yaw set-points).

    ``ref`` (n, 7): position (m), velocity feed-forward (m/s), yaw (rad), ENU.
    ``gains`` (10,): kp_xy, kd_xy, kp_z, kd_z, kp_att, kd_att, kp_yaw, kd_yaw,
    max_tilt_rad, max_climb_acc_mps2. A landed drone whose reference is not above
    it gets zero thrust (it stays on the ground). Spray is always off.
    """
    n = x.shape[0]
    g = P[13]
    for i in range(n):
        ex, ey, ez = ref[i, 0] - x[i, 0], ref[i, 1] - x[i, 1], ref[i, 2] - x[i, 2]
        out[i, 4] = 0.0
        att_sp[i, 0] = 0.0
        att_sp[i, 1] = 0.0
        att_sp[i, 2] = ref[i, 6]
        if landed[i] and ez <= 0.05:
            for a in range(4):
                out[i, a] = 0.0
            continue
        ax = gains[0] * ex + gains[1] * (ref[i, 3] - x[i, 3])
        ay = gains[0] * ey + gains[1] * (ref[i, 4] - x[i, 4])
        az = gains[2] * ez + gains[3] * (ref[i, 5] - x[i, 5])
        az = min(max(az, -gains[9]), gains[9])
        azt = az + g
        ah = math.sqrt(ax * ax + ay * ay)
        ah_max = azt * math.tan(gains[8])
        if ah > ah_max:
            ax *= ah_max / ah
            ay *= ah_max / ah
        liquid = max(x[i, 12], 0.0) * P[1]
        m = P[0] + liquid
        out[i, 0] = m * math.sqrt(ax * ax + ay * ay + azt * azt)
        psi = x[i, 8]
        fwd = ax * math.cos(psi) + ay * math.sin(psi)
        theta_d = math.atan2(fwd, azt)
        phi_d = math.atan2(ax * math.sin(psi) - ay * math.cos(psi), math.sqrt(fwd * fwd + azt * azt))
        att_sp[i, 0] = phi_d
        att_sp[i, 1] = theta_d
        eyaw = (ref[i, 6] - psi + math.pi) % TWO_PI - math.pi
        out[i, 1] = (P[2] + liquid * P[5]) * (gains[4] * (phi_d - x[i, 6]) - gains[5] * x[i, 9])
        out[i, 2] = (P[3] + liquid * P[6]) * (gains[4] * (theta_d - x[i, 7]) - gains[5] * x[i, 10])
        out[i, 3] = (P[4] + liquid * P[7]) * (gains[6] * eyaw - gains[7] * x[i, 11])

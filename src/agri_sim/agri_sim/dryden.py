"""Dryden continuous turbulence, MIL-F-8785C low-altitude form (as MIL-HDBK-1797
repeats it for h < 1000 ft), discretised exactly at the integration step.

Velocity spectra (one-sided, rad/s; V the airspeed through the frozen field)::

    Phi_u(w) = sigma_u^2 (2 L_u / (pi V)) / (1 + (L_u w / V)^2)
    Phi_v(w) = sigma_v^2 (L_v / (pi V)) (1 + 3 (L_v w / V)^2) / (1 + (L_v w / V)^2)^2
    Phi_w(w) = the same form as Phi_v with sigma_w, L_w

so that the integral of each over w in [0, inf) is sigma^2. Shaping filters::

    H_u(s) = sigma_u sqrt(2 L_u / (pi V)) / (1 + T_u s)
    H_v(s) = sigma_v sqrt(L_v / (pi V)) (1 + sqrt(3) T_v s) / (1 + T_v s)^2,  T = L / V

(H_w alike), driven by white noise of one-sided PSD 1, i.e. Wiener intensity pi.
Low-altitude scales (h in ft): L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2,
sigma_u / sigma_w = sigma_v / sigma_w = 1 / (0.177 + 0.000823 h)^0.4.

Discretisation: the five filter states (u: 1, v: 2, w: 2) follow
x_{k+1} = Phi x_k + chol(Q_d) xi_k with xi_k ~ N(0, I), Phi = exp(A h) and
Q_d = int_0^h exp(A s) B Q B^T exp(A^T s) ds (Van Loan), which is exact at the
sample instants for any step h: the samples have exactly the continuous process's
autocovariance. Each stream starts from the stationary covariance (no transient).
u is along the mean wind direction, v horizontal to its left, w up (ENU).
"""

# ruff: noqa: PLR0917  (numba kernels take positional arguments only)
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from agri_common.jit import jit_fast as njit
from agri_common.types import FloatArray
from agri_sim.errors import SimConfigError

FT_PER_M = 1.0 / 0.3048
NS = 5
"""Filter states per drone: u (1), v (2), w (2)."""
WIENER_INTENSITY = math.pi
"""White noise of one-sided PSD 1 (per rad/s) has this two-sided intensity."""


def low_altitude_scales(altitude_m: float) -> tuple[FloatArray, float]:
    """Length scales (L_u, L_v, L_w) (m) and the ratio sigma_w / sigma_u at ``altitude_m``.

    MIL-F-8785C low-altitude model, valid for 10 ft (3.05 m) <= h < 1000 ft; below
    10 ft the 10 ft values are used (the standard's floor).
    """
    if not (math.isfinite(altitude_m) and altitude_m > 0.0):
        raise SimConfigError(f"Dryden altitude {altitude_m!r} m must be finite and > 0")
    h_ft = max(altitude_m * FT_PER_M, 10.0)
    if h_ft >= 1000.0:
        raise SimConfigError(f"Dryden low-altitude model needs h < 1000 ft, got {altitude_m} m")
    base = 0.177 + 0.000823 * h_ft
    l_uv_m = h_ft / base**1.2 / FT_PER_M
    return np.array([l_uv_m, l_uv_m, h_ft / FT_PER_M]), base**0.4


def psd_one_sided(omega_radps: FloatArray, sigma_mps: float, length_m: float, airspeed_mps: float,
                  longitudinal: bool) -> FloatArray:
    """The closed-form Dryden spectrum Phi(omega) ((m/s)^2 per rad/s), one-sided."""
    x = length_m * np.asarray(omega_radps) / airspeed_mps
    k = length_m / (math.pi * airspeed_mps)
    if longitudinal:
        out: FloatArray = sigma_mps**2 * 2.0 * k / (1.0 + x * x)
    else:
        out = sigma_mps**2 * k * (1.0 + 3.0 * x * x) / (1.0 + x * x) ** 2
    return out


@dataclass(frozen=True)
class DrydenFilter:
    """The three shaping filters, continuous and exactly discretised at ``dt_s``.

    Attributes:
        sigma_mps: (3,) intensities sigma_u, sigma_v, sigma_w.
        length_m: (3,) scales L_u, L_v, L_w.
        airspeed_mps: V.
        dt_s: the discretisation step.
        A, B, C: the continuous state space (5x5, 5x3, 3x5), noise intensity pi.
        phi: exp(A dt) (5x5).
        chol_q: lower Cholesky factor of Q_d (5x5).
        p_inf: stationary state covariance (5x5); C p_inf C^T = diag(sigma^2).
    """

    sigma_mps: FloatArray
    length_m: FloatArray
    airspeed_mps: float
    dt_s: float
    A: FloatArray
    B: FloatArray
    C: FloatArray
    phi: FloatArray
    chol_q: FloatArray
    p_inf: FloatArray

    @classmethod
    def build(cls, sigma_mps: FloatArray, length_m: FloatArray, airspeed_mps: float, dt_s: float) -> DrydenFilter:
        """State space of H_u, H_v, H_w (see module doc) and its exact discretisation."""
        sigma = np.asarray(sigma_mps, dtype=np.float64)
        length = np.asarray(length_m, dtype=np.float64)
        if not (np.all(np.isfinite(sigma)) and np.all(sigma > 0.0) and np.all(length > 0.0)):
            raise SimConfigError(f"Dryden intensities {sigma} and scales {length} must be > 0")
        if not (airspeed_mps > 0.0 and dt_s > 0.0):
            raise SimConfigError(f"Dryden airspeed {airspeed_mps} m/s and step {dt_s} s must be > 0")
        A, B, C = np.zeros((NS, NS)), np.zeros((NS, 3)), np.zeros((3, NS))
        t_u = length[0] / airspeed_mps
        A[0, 0], B[0, 0] = -1.0 / t_u, 1.0
        C[0, 0] = sigma[0] * math.sqrt(2.0 * length[0] / (math.pi * airspeed_mps)) / t_u
        for axis, row in ((1, 1), (2, 3)):  # (1 + sqrt(3) T s) / (1 + T s)^2, controllable form
            t = length[axis] / airspeed_mps
            k = sigma[axis] * math.sqrt(length[axis] / (math.pi * airspeed_mps))
            A[row, row + 1] = 1.0
            A[row + 1, row], A[row + 1, row + 1] = -1.0 / t**2, -2.0 / t
            B[row + 1, axis] = 1.0
            C[axis, row], C[axis, row + 1] = k / t**2, k * math.sqrt(3.0) / t
        q = WIENER_INTENSITY * (B @ B.T)
        van_loan = scipy.linalg.expm(np.block([[-A, q], [np.zeros((NS, NS)), A.T]]) * dt_s)
        phi = van_loan[NS:, NS:].T
        q_d = phi @ van_loan[:NS, NS:]
        q_d = 0.5 * (q_d + q_d.T)
        p_inf = scipy.linalg.solve_continuous_lyapunov(A, -q)
        return cls(sigma_mps=sigma, length_m=length, airspeed_mps=float(airspeed_mps), dt_s=float(dt_s), A=A, B=B,
                   C=C, phi=phi, chol_q=np.linalg.cholesky(q_d), p_inf=0.5 * (p_inf + p_inf.T))

    def output_variance(self) -> FloatArray:
        """(3,) stationary variance of u, v, w from the state space (equals sigma^2)."""
        out: FloatArray = np.diag(self.C @ self.p_inf @ self.C.T).copy()
        return out

    def initial_states(self, rng: np.random.Generator) -> FloatArray:
        """(NS,) one draw from the stationary state distribution."""
        out: FloatArray = np.linalg.cholesky(self.p_inf) @ rng.standard_normal(NS)
        return out


@njit
def run_filters(phi: FloatArray, chol_q: FloatArray, c: FloatArray, basis: FloatArray, state: FloatArray,
                xi: FloatArray, out: FloatArray) -> None:  # pragma: no cover - numba
    """Step every drone's filters over ``xi.shape[0]`` samples.

    ``state`` (n, NS) is advanced in place; ``xi`` (steps, n, NS) unit normals;
    ``out`` (steps, 3, n) receives the ENU turbulence velocity at each sample *before*
    the step (the first output is the current state's); ``basis`` (3, 3) rows
    e_u, e_v, e_w in ENU; ``c`` (3, NS).
    """
    steps, n = xi.shape[0], xi.shape[1]
    nxt = np.empty(NS)
    for k in range(steps):
        for i in range(n):
            y_u = c[0, 0] * state[i, 0]
            y_v = c[1, 1] * state[i, 1] + c[1, 2] * state[i, 2]
            y_w = c[2, 3] * state[i, 3] + c[2, 4] * state[i, 4]
            for a in range(3):
                out[k, a, i] = y_u * basis[0, a] + y_v * basis[1, a] + y_w * basis[2, a]
            for r in range(NS):
                acc = 0.0
                for s in range(NS):
                    acc += phi[r, s] * state[i, s] + chol_q[r, s] * xi[k, i, s]
                nxt[r] = acc
            for r in range(NS):
                state[i, r] = nxt[r]

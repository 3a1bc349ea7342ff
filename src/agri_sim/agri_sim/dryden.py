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

Airspeed (issue #5): V is each drone's own airspeed, |v - W_mean| (the frozen field
moves with the mean wind), floored at ``v_min``, and held over each control step.
The simulator uses the *spatial* form of the same filters: with T = L / V, a time
step h is a distance step V h through the frozen field, so one substep of the
filters is their exact discretisation over eps = V h / L. In states normalised to
unit stationary covariance (z, independent of V) the exact step is closed-form:

    u:    z' = exp(-eps) z + sqrt(1 - exp(-2 eps)) xi,                   u = sigma_u z
    v, w: z' = exp(-eps) [[1 + eps, eps], [-eps, 1 - eps]] z + chol(Q) xi,
          Q = I - Phi Phi^T,                         v = sigma_v (z_1 + sqrt(3) z_2) / 2

(:func:`step_coefficients`; the same autocovariance as the Van Loan discretisation of
:class:`DrydenFilter` at that airspeed, to 1e-12). As the state keeps unit covariance
whatever eps, a changing airspeed changes only how fast the drone moves through the
field: the samples are exact draws of the frozen field at the distances flown.

The floor: as V -> 0 the form degenerates (T = L / V -> infinity: the spectra collapse
onto omega = 0, Phi -> I and the drone would sit in one frozen gust for ever), and the
frozen-field hypothesis behind T = L / V needs the air to move past the drone faster
than the turbulent fluctuations themselves (sigma_u = 0.8 m/s by default); slower
than that, eddies evolve in place rather than being carried past. The default
floor, 1 m/s (about sigma_u), bounds the correlation times by L_u / 1 m/s = 37 s (u,
v) and L_w / 1 m/s = 5 s (w) at 5 m. With the default 3 m/s wind it binds only when a
drone flies downwind at 2-4 m/s (it hovers at V = 3 m/s, flies its 4 m/s passes
at 1-7 m/s).
"""

# ruff: noqa: PLR0917  (numba kernels take positional arguments only)
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from agri_common.jit import jit_fast as njit
from agri_common.jit import jit_fast_inline as njit_inline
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


SERIES_EPS_MAX = 0.5
"""Below this eps the noise covariance of the second-order filter is summed as a series
(its closed form loses digits to cancellation for small eps: Q_11 ~ 4/3 eps^3)."""
SERIES_TERMS = 28
"""Most terms of that series (the 28th is below 1e-25 of the first at eps = 0.5); it stops
once a term is below 1e-18 of the sum (5-7 terms at the simulator's eps ~ 1e-4..1e-2)."""
SQRT3 = math.sqrt(3.0)


@njit_inline
def _second_order(eps: float) -> tuple[float, float, float, float, float, float, float]:  # pragma: no cover
    """Exact normalised step of (1 + sqrt(3) T s) / (1 + T s)^2 over eps = V h / L:
    Phi (4 entries, row-major) and the lower Cholesky factor of Q = I - Phi Phi^T (l11, l21, l22).

    Q = 4 int_0^eps g g^T ds with g(s) = exp(-s) (s, 1 - s): summed as a power series for
    small eps (no cancellation), closed form above."""
    ex = math.exp(-eps)
    e2 = ex * ex
    if eps < SERIES_EPS_MAX:
        # 4 int s^k exp(-2 s) ds = 4 sum_n (-2)^n / n! eps^(n + k + 1) / (n + k + 1)
        q11 = 0.0
        q22 = 0.0
        c = 4.0  # 4 (-2)^n / n!
        pw = eps  # eps^(n + 1)
        for n in range(SERIES_TERMS):
            t11 = c * pw * eps * eps / (n + 3)
            t22 = c * (pw / (n + 1) - 2.0 * pw * eps / (n + 2) + pw * eps * eps / (n + 3))
            q11 += t11
            q22 += t22
            if abs(t11) <= 1e-18 * q11 and abs(t22) <= 1e-18 * q22:
                break  # alternating, decreasing terms (2 eps < n + 1): the rest is below the last
            c *= -2.0 / (n + 1)
            pw *= eps
    else:
        q11 = 1.0 - e2 * (1.0 + 2.0 * eps + 2.0 * eps * eps)
        q22 = 1.0 - e2 * (1.0 - 2.0 * eps + 2.0 * eps * eps)
    q12 = 2.0 * eps * eps * e2
    l11 = math.sqrt(q11)
    l21 = q12 / l11 if l11 > 0.0 else 0.0
    l22 = math.sqrt(max(q22 - l21 * l21, 0.0))
    return ex * (1.0 + eps), ex * eps, -ex * eps, ex * (1.0 - eps), l11, l21, l22


@njit
def step_coefficients(eps_u: float, eps_vw: float) -> FloatArray:  # pragma: no cover - numba
    """(10,) the normalised one-step coefficients (see the module doc) for eps = V h / L:
    [a_u, b_u, phi11, phi12, phi21, phi22, l11, l21, l22, 0] (u with ``eps_u``, the
    second-order filter with ``eps_vw``)."""
    out = np.zeros(10)
    out[0] = math.exp(-eps_u)
    out[1] = math.sqrt(-math.expm1(-2.0 * eps_u))
    c = _second_order(eps_vw)
    for a in range(7):
        out[2 + a] = c[a]
    return out


@njit
def airspeed_turbulence(x: FloatArray, steady: FloatArray, basis: FloatArray, shape: FloatArray, state: FloatArray,
                        xi: FloatArray, row0: int, out: FloatArray) -> None:  # pragma: no cover - numba
    """One control step of every drone's filters at its own airspeed.

    ``x`` (n, >= 6) drone states (velocity in columns 3:6), ``steady`` (3,) mean wind,
    ``basis`` (3, 3) rows e_u, e_v, e_w in ENU, ``shape`` (8,) [sigma_u, sigma_v, sigma_w,
    L_u, L_v, L_w, v_min, h]; ``state`` (n, NS) normalised filter states, advanced in place
    by ``out.shape[0]`` substeps with the unit normals ``xi[row0 + j, i]``; ``out``
    (substeps, 3, n) receives the ENU turbulence velocity at each substep, taken before
    that substep's update (the first output is the current state's). The airspeed
    V = max(|v - steady|, v_min) of the state at the control step's start is held.
    """
    n, n_sub = x.shape[0], out.shape[0]
    su, sv, sw = shape[0], shape[1], shape[2]
    for i in range(n):
        rx, ry, rz = x[i, 3] - steady[0], x[i, 4] - steady[1], x[i, 5] - steady[2]
        ds = max(math.sqrt(rx * rx + ry * ry + rz * rz), shape[6]) * shape[7]
        a_u = math.exp(-ds / shape[3])
        b_u = math.sqrt(-math.expm1(-2.0 * ds / shape[3]))
        v11, v12, v21, v22, vl11, vl21, vl22 = _second_order(ds / shape[4])
        w11, w12, w21, w22, wl11, wl21, wl22 = _second_order(ds / shape[5])
        z0, z1, z2, z3, z4 = state[i, 0], state[i, 1], state[i, 2], state[i, 3], state[i, 4]
        for j in range(n_sub):
            y_u = su * z0
            y_v = 0.5 * sv * (z1 + SQRT3 * z2)
            y_w = 0.5 * sw * (z3 + SQRT3 * z4)
            for a in range(3):
                out[j, a, i] = y_u * basis[0, a] + y_v * basis[1, a] + y_w * basis[2, a]
            k = row0 + j
            g0, g1, g2, g3, g4 = xi[k, i, 0], xi[k, i, 1], xi[k, i, 2], xi[k, i, 3], xi[k, i, 4]
            z0 = a_u * z0 + b_u * g0
            z1, z2 = v11 * z1 + v12 * z2 + vl11 * g1, v21 * z1 + v22 * z2 + vl21 * g1 + vl22 * g2
            z3, z4 = w11 * z3 + w12 * z4 + wl11 * g3, w21 * z3 + w22 * z4 + wl21 * g3 + wl22 * g4
        state[i, 0], state[i, 1], state[i, 2], state[i, 3], state[i, 4] = z0, z1, z2, z3, z4

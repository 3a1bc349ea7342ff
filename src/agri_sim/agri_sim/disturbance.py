"""Disturbances: steady wind, gusts (discrete 1-cos or Dryden turbulence), drag switch,
bounded random d_v and d_omega, all in one config with a seed.

Wind (ENU, horizontal): a steady wind of ``wind_speed_mps`` blowing *toward*
``wind_direction_rad`` (counter-clockwise from +x east), plus discrete gusts of the
1-cos shape (as in MIL-F-8785C / CS-25 discrete gusts)::

    g(t) = A/2 (1 - cos(2 pi (t - t0) / d))   for t0 <= t < t0 + d, else 0

one gust at a time per drone, with the start gap uniform in ``gust_gap_s``, the
length d uniform in ``gust_duration_s``, the direction the mean wind direction
+- ``gust_direction_spread_rad`` (uniform) and the amplitude
A = (gust_peak_mps - wind_speed_mps) * U(gust_min_fraction, 1), so that the total
wind speed never exceeds ``gust_peak_mps`` (default: 3 m/s steady, gusts to 5 m/s).
Each drone has its own gust stream (a formation 30 m wide does not meet one gust
front at the same instant), drawn from its own child of the seed, so drone i's
gusts do not depend on how many drones fly.

Dryden (``gust_model="dryden"``): continuous turbulence from the MIL-F-8785C
low-altitude shaping filters (:mod:`agri_sim.dryden`) at ``dryden_altitude_m``,
each drone's filters at its own airspeed |v - steady wind| (floored at
``dryden_min_airspeed_mps``, held over each control step), driven by seeded white
noise and discretised exactly at the integration step (1 kHz), one stream per
drone, added to the steady wind at every RK4 substep. Intensity: sigma_u = sigma_v =
(gust_peak_mps - wind_speed_mps) / ``dryden_peak_factor`` and sigma_w = sigma_u
times the standard's low-altitude ratio (0.51 at 5 m). The default peak factor
makes the wind speed reach about ``gust_peak_mps`` over the paper's mission:
with 3 m/s and gusts to 5 m/s, sigma_u = 0.80 m/s, and the largest wind speed in
234 s is 5.0 m/s in the median over seeds (the standard's own law,
sigma_w = 0.1 W20 with W20 = 3 m/s, would give sigma_u = 0.58 m/s).

d_v and d_omega: independent uniform draws in +-``dv_max_mps2`` and
+-``domega_max_radps2`` per axis, held for one control period (zero-order hold),
drawn in blocks from one generator. Everything is a pure function of the seed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agri_common.types import FloatArray
from agri_sim.dryden import NS, DrydenFilter, airspeed_turbulence, low_altitude_scales
from agri_sim.errors import SimConfigError

GUST_START = 0
GUST_DURATION = 1
GUST_AMP = slice(2, 5)
NG = 5
"""Layout of the per-drone current-gust array (n, NG): start (s), length (s), amplitude vector (m/s)."""

NOISE_BLOCK_STEPS = 256
GUST_MODELS = ("one_minus_cos", "dryden")


@dataclass(frozen=True)
class DisturbanceConfig:
    """All disturbances of one run (ENU, SI). Defaults: 3 m/s wind, gusts to 5 m/s."""

    wind_speed_mps: float = 3.0
    wind_direction_rad: float = 0.0
    gust_peak_mps: float = 5.0
    gust_min_fraction: float = 0.3
    gust_duration_s: tuple[float, float] = (1.0, 4.0)
    gust_gap_s: tuple[float, float] = (2.0, 8.0)
    gust_direction_spread_rad: float = math.radians(20.0)
    gusts_enabled: bool = True
    drag_enabled: bool = True
    dv_max_mps2: float = 0.2
    domega_max_radps2: float = 0.5
    seed: int = 0
    gust_model: str = "one_minus_cos"
    dryden_min_airspeed_mps: float = 1.0
    dryden_altitude_m: float = 5.0
    dryden_peak_factor: float = 2.5

    def __post_init__(self) -> None:
        nonneg = ("wind_speed_mps", "gust_min_fraction", "gust_direction_spread_rad", "dv_max_mps2",
                  "domega_max_radps2")
        for name in nonneg:
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise SimConfigError(f"disturbance parameter {name}={value!r} must be finite and >= 0")
        if not math.isfinite(self.wind_direction_rad):
            raise SimConfigError(f"disturbance parameter wind_direction_rad={self.wind_direction_rad!r} is not finite")
        if not self.gust_min_fraction <= 1.0:
            raise SimConfigError(f"gust_min_fraction={self.gust_min_fraction!r} must be <= 1")
        if self.gusts_enabled and not (math.isfinite(self.gust_peak_mps) and self.gust_peak_mps >= self.wind_speed_mps):
            raise SimConfigError(
                f"gust_peak_mps={self.gust_peak_mps!r} must be finite and >= wind_speed_mps={self.wind_speed_mps!r}"
            )
        for name in ("gust_duration_s", "gust_gap_s"):
            lo, hi = (float(v) for v in getattr(self, name))
            if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo <= hi):
                raise SimConfigError(f"disturbance parameter {name}=({lo}, {hi}) must satisfy 0 < low <= high")
            object.__setattr__(self, name, (lo, hi))
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise SimConfigError(f"disturbance seed={self.seed!r} must be a non-negative integer")
        if self.gust_model not in GUST_MODELS:
            raise SimConfigError(f"gust_model={self.gust_model!r} must be one of {', '.join(GUST_MODELS)}")
        for name in ("dryden_min_airspeed_mps", "dryden_altitude_m", "dryden_peak_factor"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise SimConfigError(f"disturbance parameter {name}={value!r} must be finite and > 0")
        if self.gust_model == "dryden":
            low_altitude_scales(self.dryden_altitude_m)  # refuses h >= 1000 ft

    @property
    def dryden(self) -> bool:
        """Dryden turbulence is on (the model is selected, gusts are enabled and above the wind)."""
        return self.gust_model == "dryden" and self.gusts_enabled and self.gust_peak_mps > self.wind_speed_mps

    def dryden_intensities(self) -> tuple[FloatArray, FloatArray]:
        """(sigma_u, sigma_v, sigma_w) (m/s) and (L_u, L_v, L_w) (m) of this config."""
        lengths, ratio_w = low_altitude_scales(self.dryden_altitude_m)
        sigma_u = (self.gust_peak_mps - self.wind_speed_mps) / self.dryden_peak_factor
        return np.array([sigma_u, sigma_u, sigma_u * ratio_w]), lengths

    def dryden_filter(self, dt_s: float, airspeed_mps: float) -> DrydenFilter:
        """The Dryden filters of this config at one airspeed (floored), discretised at ``dt_s``."""
        sigma, lengths = self.dryden_intensities()
        return DrydenFilter.build(sigma, lengths, max(airspeed_mps, self.dryden_min_airspeed_mps), dt_s)

    @classmethod
    def calm(cls, seed: int = 0) -> DisturbanceConfig:
        """No wind, no gusts, no drag, no random disturbances."""
        return cls(wind_speed_mps=0.0, gusts_enabled=False, drag_enabled=False, dv_max_mps2=0.0,
                   domega_max_radps2=0.0, seed=seed)

    def steady_wind_mps(self) -> FloatArray:
        """(3,) steady wind vector (ENU, m/s)."""
        c, s = math.cos(self.wind_direction_rad), math.sin(self.wind_direction_rad)
        return np.array([self.wind_speed_mps * c, self.wind_speed_mps * s, 0.0])


def gust_wind(t_s: float, gust: FloatArray, steady: FloatArray) -> FloatArray:
    """Wind (n, 3) at ``t_s`` from the current gusts (n, NG) and the steady wind (3,)."""
    tau = (t_s - gust[:, GUST_START]) / gust[:, GUST_DURATION]
    active = (tau >= 0.0) & (tau < 1.0)
    shape = np.where(active, 0.5 * (1.0 - np.cos(2.0 * np.pi * np.where(active, tau, 0.0))), 0.0)
    return steady[None, :] + shape[:, None] * gust[:, GUST_AMP]


class DisturbanceProcess:
    """The random part of a run: per-drone gust streams and the d_v, d_omega blocks.

    ``advance_to(t_s)`` renews the gusts that ended before ``t_s``; ``noise(k)``
    gives the (n, 6) disturbance [d_v, d_omega] of control step ``k``, which must be
    asked for in increasing order (as the stepper does).
    """

    def __init__(self, config: DisturbanceConfig, n_drones: int, substeps: int = 10,
                 integration_dt_s: float = 0.001) -> None:
        self.config = config
        self.n = n_drones
        self.substeps = substeps
        self.integration_dt_s = integration_dt_s
        self._turb_zero = np.zeros((substeps, 3, n_drones))
        seq = np.random.SeedSequence(config.seed)
        noise_seq, *gust_seqs = seq.spawn(n_drones + 1)
        self._noise_rng = np.random.default_rng(noise_seq)
        self._gust_rngs = [np.random.default_rng(s) for s in gust_seqs]
        self.steady = config.steady_wind_mps()
        self.gust = np.zeros((n_drones, NG))
        self.gust[:, GUST_DURATION] = 1.0
        self.gust[:, GUST_START] = math.inf
        self._next_change_s = math.inf
        self.dryden = config.dryden
        self._turb_out = np.zeros((substeps, 3, n_drones))
        self._turb_k = -1  # the control step whose turbulence _turb_out holds
        self._xi = np.zeros((NOISE_BLOCK_STEPS * substeps, n_drones, NS))
        self._xi_first = -NOISE_BLOCK_STEPS
        if self.dryden:
            sigma, lengths = config.dryden_intensities()
            self._shape = np.array([*sigma, *lengths, config.dryden_min_airspeed_mps, integration_dt_s])
            cw, sw = math.cos(config.wind_direction_rad), math.sin(config.wind_direction_rad)
            self._basis = np.array([[cw, sw, 0.0], [-sw, cw, 0.0], [0.0, 0.0, 1.0]])
            self._turb_rngs = [np.random.default_rng(g.spawn(1)[0]) for g in gust_seqs]
            # normalised filter states (unit stationary covariance): each stream starts stationary
            self._turb_state = np.array([r.standard_normal(NS) for r in self._turb_rngs]).reshape(n_drones, NS)
        elif config.gusts_enabled and config.gust_peak_mps > config.wind_speed_mps:
            for i in range(n_drones):
                self._draw_gust(i, 0.0)
            self._next_change_s = float(np.min(self.gust[:, GUST_START] + self.gust[:, GUST_DURATION]))
        self._bounds = np.array([config.dv_max_mps2] * 3 + [config.domega_max_radps2] * 3)
        self._any_noise = bool(np.any(self._bounds > 0.0))
        self._block = np.zeros((NOISE_BLOCK_STEPS, n_drones, 6))
        self._block_first = -NOISE_BLOCK_STEPS

    def _draw_gust(self, i: int, after_s: float) -> None:
        c = self.config
        rng = self._gust_rngs[i]
        gap = rng.uniform(*c.gust_gap_s)
        duration = rng.uniform(*c.gust_duration_s)
        amp = (c.gust_peak_mps - c.wind_speed_mps) * rng.uniform(c.gust_min_fraction, 1.0)
        direction = c.wind_direction_rad + rng.uniform(-1.0, 1.0) * c.gust_direction_spread_rad
        self.gust[i, GUST_START] = after_s + gap
        self.gust[i, GUST_DURATION] = duration
        self.gust[i, GUST_AMP] = (amp * math.cos(direction), amp * math.sin(direction), 0.0)

    def advance_to(self, t_s: float) -> None:
        """Renew every gust that has ended at or before ``t_s``."""
        if t_s < self._next_change_s:
            return
        end = self.gust[:, GUST_START] + self.gust[:, GUST_DURATION]
        for i in np.flatnonzero(end <= t_s):
            self._draw_gust(int(i), float(end[i]))
        self._next_change_s = float(np.min(self.gust[:, GUST_START] + self.gust[:, GUST_DURATION]))

    def noise(self, k: int) -> FloatArray:
        """(n, 6) [d_v (m/s^2), d_omega (rad/s^2)] held over control step ``k``."""
        if not self._any_noise:
            zero: FloatArray = self._block[0]
            return zero
        while k >= self._block_first + NOISE_BLOCK_STEPS:
            self._block = self._noise_rng.uniform(-1.0, 1.0, (NOISE_BLOCK_STEPS, self.n, 6)) * self._bounds
            self._block_first += NOISE_BLOCK_STEPS
        if k < self._block_first:
            raise SimConfigError(f"disturbance noise asked for step {k} after step {self._block_first}")
        row: FloatArray = self._block[k - self._block_first]
        return row

    def turbulence(self, k: int, x: FloatArray | None = None) -> FloatArray:
        """(substeps, 3, n) turbulence velocity (m/s, ENU) at the substeps of control step ``k``
        (zeros unless Dryden).

        With Dryden, each drone's filters run at its airspeed in ``x`` (n, >= 6), the
        states at step ``k``: ask for every step in order, ``k`` = the last step asked
        for (returned again, ``x`` unused) or the next one (generated, ``x`` needed).
        """
        if not self.dryden:
            return self._turb_zero
        if k == self._turb_k:
            return self._turb_out
        if k != self._turb_k + 1:
            raise SimConfigError(f"turbulence asked for step {k} after step {self._turb_k}: steps go one by one")
        if x is None:
            raise SimConfigError("Dryden turbulence needs the drone states (their airspeeds)")
        if k >= self._xi_first + NOISE_BLOCK_STEPS:
            steps = NOISE_BLOCK_STEPS * self.substeps
            self._xi = np.stack([r.standard_normal((steps, NS)) for r in self._turb_rngs], axis=1)
            self._xi_first += NOISE_BLOCK_STEPS
        airspeed_turbulence(x, self.steady, self._basis, self._shape, self._turb_state, self._xi,
                            (k - self._xi_first) * self.substeps, self._turb_out)
        self._turb_k = k
        return self._turb_out

    def warm_up(self, x: FloatArray) -> None:
        """Compile or load the turbulence kernel now, on scratch copies (no state change)."""
        if self.dryden:
            airspeed_turbulence(x, self.steady, self._basis, self._shape, self._turb_state.copy(), self._xi, 0,
                                self._turb_out.copy())

    def wind(self, t_s: float, x: FloatArray | None = None) -> FloatArray:
        """(n, 3) wind at ``t_s`` (valid for ``t_s`` up to the next renewal; with Dryden, at the
        start of the control step that holds ``t_s``, which must be the last step asked for or
        the next, and ``x`` the states at that step; see :meth:`turbulence`)."""
        w = gust_wind(t_s, self.gust, self.steady)
        if self.dryden:
            k = math.floor(t_s / (self.substeps * self.integration_dt_s) + 1e-9)
            w = w + self.turbulence(k, x)[0].T
        return w

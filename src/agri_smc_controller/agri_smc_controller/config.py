"""Typed, validated configuration of the SMC and PID controllers.

Defaults: the paper's Table 1 gains (c1/k1/k2 = 8/6/10, c2/k3/k4 = 9/5/12). The
paper gives no reaching gains eta, disturbance bounds or boundary layers; the
defaults below are sized for the 24-40 kg vehicle of :mod:`agri_common.vehicle`:

- ``eta1_mps2 = 0.05`` and ``d_v_mps2 = 0.3``: a 5 m/s gust on a 0.5 N/(m/s)^2 drag
  area gives about 12 N, i.e. 0.3 m/s^2 on a 40 kg drone;
- ``eta2_radps2 = 0.1`` and ``d_omega_radps2 = 1.0``: unmodelled torques (rotor
  drag, liquid slosh) of a few N m on J = 2 kg m^2;
- boundary layers ``phi1_mps = 0.2`` (S1 is a velocity, m/s) and
  ``phi2_radps = 0.5`` (S2 is an angular rate, rad/s);
- ``eps = 0.01``: regularisation of (S^T)^-1 e^T e as S (e^T e) / (|S|^2 + eps), which
  bounds that term by |e^T e| / (2 sqrt(eps));
- ``approach_speed_mps = 0.3``: level of the smooth saturation of (k1 + c1) e1 in S1
  (only felt far from the path: a 2 m start offset, a reference step). Sliding in, the
  law asks up to (k1 + c1) v_max = 4.2 m/s^2 where the saturation bends; it must stay
  well below the 6.9 m/s^2 the 35 deg tilt gives (0.5 m/s limit-cycles in the sim).

Every gain must be > 0 (bounds >= 0); :class:`ControllerConfigError` names the
offending parameter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from enum import Enum

from agri_common.vehicle import VehicleParams
from agri_smc_controller.errors import ControllerConfigError


class Switching(Enum):
    """Switching term of the sliding-mode laws."""

    SGN = "sgn"  # signum, as printed in the paper (chatters)
    SAT = "sat"  # boundary-layer saturation sat(S / Phi)


class FeedForward(Enum):
    """How the attitude loop gets Theta_d_dot and Theta_d_ddot."""

    MODEL = "model"  # from the model-predicted derivatives of a_d (default; no noise amplification)
    DIFFERENCE = "difference"  # backward differences of the set-points at the control rate


class Method(Enum):
    """Which controller a runtime uses."""

    SMC = "smc"
    PID = "pid"


def _check_positive(obj: object, names: tuple[str, ...], strict: bool, what: str) -> None:
    for name in names:
        value = float(getattr(obj, name))
        ok = math.isfinite(value) and (value > 0.0 if strict else value >= 0.0)
        if not ok:
            bound = "> 0" if strict else ">= 0"
            raise ControllerConfigError(f"{what} {name} must be {bound} and finite, got {value!r}")


@dataclass(frozen=True)
class SmcGains:
    """Gains of the translational (c1, k1, k2) and attitude (c2, k3, k4) SMC laws."""

    c1: float = 8.0
    k1: float = 6.0
    k2: float = 10.0
    eta1_mps2: float = 0.05
    d_v_mps2: float = 0.3
    c2: float = 9.0
    k3: float = 5.0
    k4: float = 12.0
    eta2_radps2: float = 0.1
    d_omega_radps2: float = 1.0
    phi1_mps: float = 0.2
    phi2_radps: float = 0.5
    eps: float = 1e-2
    approach_speed_mps: float = 0.3

    def __post_init__(self) -> None:
        _check_positive(self, ("c1", "k1", "k2", "eta1_mps2", "c2", "k3", "k4", "eta2_radps2",
                               "phi1_mps", "phi2_radps", "eps", "approach_speed_mps"), True, "smc gain")
        _check_positive(self, ("d_v_mps2", "d_omega_radps2"), False, "smc disturbance bound")


@dataclass(frozen=True)
class PidGains:
    """Gains of the cascaded PID baseline (position PID -> angle P -> body-rate PD).

    Position loop (per axis, horizontal xy / vertical z): acceleration command
    ``a = a_ref + kp e_p + kd e_v + ki int(e_p)`` with reference velocity and
    acceleration feed-forward; natural frequency about 2 rad/s, damping 1.
    Angle loop: body-rate set-point ``kp_att * e_att`` (1/s). Rate loop: angular
    acceleration ``kp_rate (w_d - w) + ki_rate int(w_d - w)`` (1/s, 1/s^2).
    Values are those of a well-damped PX4-style cascade scaled to this vehicle.
    """

    kp_xy: float = 4.0
    kd_xy: float = 4.0
    ki_xy: float = 0.5
    kp_z: float = 6.0
    kd_z: float = 5.0
    ki_z: float = 1.0
    integral_limit_m_s: float = 2.0
    kp_att: float = 8.0
    kp_rate: float = 30.0
    ki_rate: float = 5.0
    kp_yaw: float = 4.0
    kp_yaw_rate: float = 10.0
    rate_integral_limit_rad: float = 0.5

    def __post_init__(self) -> None:
        names = tuple(f.name for f in fields(self))
        _check_positive(self, names, True, "pid gain")


@dataclass(frozen=True)
class ControllerLimits:
    """Actuator and attitude limits; the defaults are the default vehicle's
    (:class:`agri_common.vehicle.VehicleParams`), so the two never drift apart."""

    max_thrust_n: float = VehicleParams.max_thrust_n
    min_thrust_n: float = VehicleParams.min_thrust_n
    max_tilt_rad: float = VehicleParams.max_tilt_rad
    max_moment_nm: tuple[float, float, float] = VehicleParams.max_moment_nm
    min_cos_pitch: float = math.cos(math.radians(85.0))
    """Guard of the Euler-rate matrix W, singular at pitch = +-90 deg."""
    min_vertical_accel_mps2: float = 0.5
    """Floor of the commanded upward acceleration, so the thrust direction stays defined."""

    def __post_init__(self) -> None:
        _check_positive(self, ("max_thrust_n", "min_cos_pitch", "min_vertical_accel_mps2"), True, "limit")
        _check_positive(self, ("min_thrust_n",), False, "limit")
        if not self.min_thrust_n < self.max_thrust_n:
            raise ControllerConfigError(f"limit min_thrust_n={self.min_thrust_n} must be < max_thrust_n")
        if not 0.0 < self.max_tilt_rad < math.pi / 2:
            raise ControllerConfigError(f"limit max_tilt_rad must be in (0, pi/2), got {self.max_tilt_rad!r}")
        moments = tuple(float(m) for m in self.max_moment_nm)
        if len(moments) != 3 or not all(math.isfinite(m) and m > 0 for m in moments):
            raise ControllerConfigError(f"limit max_moment_nm must be 3 numbers > 0, got {moments!r}")
        object.__setattr__(self, "max_moment_nm", moments)

    @classmethod
    def from_vehicle(cls, vehicle: VehicleParams, max_tilt_rad: float | None = None) -> ControllerLimits:
        """Limits of ``vehicle`` (tilt from the vehicle unless given)."""
        return cls(
            max_thrust_n=vehicle.max_thrust_n, min_thrust_n=vehicle.min_thrust_n,
            max_tilt_rad=vehicle.max_tilt_rad if max_tilt_rad is None else max_tilt_rad,
            max_moment_nm=vehicle.max_moment_nm,
        )


@dataclass(frozen=True)
class SmcConfig:
    """Everything the SMC needs besides the state: gains, switching, limits, vehicle."""

    gains: SmcGains = field(default_factory=SmcGains)
    switching: Switching = Switching.SAT
    limits: ControllerLimits = field(default_factory=ControllerLimits)
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    control_rate_hz: float = 100.0
    feedforward: FeedForward = FeedForward.MODEL
    reference_filter_s: float = 0.2
    """Time constant of the first-order filter on the reference acceleration feed-forward (0 = none).

    Sampled references whose acceleration comes from finite differences carry
    sample-to-sample noise that the jerk feed-forward would amplify (the formation's
    references of 2026-12-14 jump by up to 5 m/s^2 between 10 ms samples). The lag
    costs jerk * tau of feed-forward, about 3 mm of tracking for 2 m/s^3."""
    disturbance_filter_s: float = 0.3
    """Time constant of the estimate of the unmodelled acceleration (drag, wind) that the model
    feed-forward adds to its prediction (0 = no estimate)."""
    setpoint_filter_s: float = 0.0
    """Time constant of the first-order filter on the differenced set-points (DIFFERENCE only; 0 = none)."""

    def __post_init__(self) -> None:
        _check_positive(self, ("control_rate_hz",), True, "smc")
        _check_positive(self, ("setpoint_filter_s", "reference_filter_s", "disturbance_filter_s"), False, "smc")


@dataclass(frozen=True)
class PidConfig:
    """Configuration of the cascaded PID baseline."""

    gains: PidGains = field(default_factory=PidGains)
    limits: ControllerLimits = field(default_factory=ControllerLimits)
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    control_rate_hz: float = 100.0

    def __post_init__(self) -> None:
        _check_positive(self, ("control_rate_hz",), True, "pid")

"""ROS parameters of controller_node and controller_container, ROS-free.

One table (:data:`PARAMETERS`) gives every parameter's name, default and
description; :func:`build_settings` turns a mapping of values into validated
typed configs (raising :class:`ControllerConfigError` naming the parameter). The
nodes declare the table with ParameterDescriptors and call :func:`build_settings`
in their set-parameters callback, so a bad value is rejected with that reason.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TypeVar

from agri_common.vehicle import VehicleParams
from agri_smc_controller.config import (
    ControllerLimits,
    FeedForward,
    Method,
    PidConfig,
    PidGains,
    SmcConfig,
    SmcGains,
    Switching,
)
from agri_smc_controller.errors import ControllerConfigError
from agri_smc_controller.pid import PidController
from agri_smc_controller.runtime import RuntimeConfig
from agri_smc_controller.smc import SmcController

ParamValue = bool | int | float | str


@dataclass(frozen=True)
class ParamSpec:
    """One ROS parameter: name, default (its type is the parameter type), description."""

    name: str
    default: ParamValue
    description: str


_G = SmcGains()
_P = PidGains()
_PID_GAINS: tuple[tuple[str, str], ...] = (
    ("kp_xy", "horizontal position gain (1/s^2)"),
    ("kd_xy", "horizontal velocity gain (1/s)"),
    ("ki_xy", "horizontal integral gain (1/s^3)"),
    ("kp_z", "vertical position gain (1/s^2)"),
    ("kd_z", "vertical velocity gain (1/s)"),
    ("ki_z", "vertical integral gain (1/s^3)"),
    ("integral_limit_m_s", "bound of the position error integral (m s)"),
    ("kp_att", "angle loop gain (1/s)"),
    ("kp_rate", "body-rate loop gain (1/s)"),
    ("ki_rate", "body-rate integral gain (1/s^2)"),
    ("kp_yaw", "yaw angle gain (1/s)"),
    ("kp_yaw_rate", "yaw rate gain (1/s)"),
    ("rate_integral_limit_rad", "bound of the body-rate error integral (rad)"),
)
"""The cascaded PID baseline's gains (:class:`PidGains`), each a ``pid_<name>`` parameter."""
PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec("method", "smc", "controller: 'smc' (sliding mode, the paper's §3) or 'pid' (cascaded baseline)"),
    ParamSpec("control_rate_hz", 100.0, "control rate (Hz); real-time timer and nominal differencing step"),
    ParamSpec("switching", "sat", "SMC switching term: 'sat' (boundary layer) or 'sgn' (signum, chatters)"),
    ParamSpec("feedforward", "model", "attitude set-point derivatives: 'model' or 'difference'"),
    ParamSpec("c1", _G.c1, "translational SMC gain c1 (1/s), > 0 (Table 1: 8)"),
    ParamSpec("k1", _G.k1, "translational SMC gain k1 (1/s), > 0 (Table 1: 6)"),
    ParamSpec("k2", _G.k2, "translational SMC gain k2 (1/s), > 0 (Table 1: 10)"),
    ParamSpec("c2", _G.c2, "attitude SMC gain c2 (1/s), > 0 (Table 1: 9)"),
    ParamSpec("k3", _G.k3, "attitude SMC gain k3 (1/s), > 0 (Table 1: 5)"),
    ParamSpec("k4", _G.k4, "attitude SMC gain k4 (1/s), > 0 (Table 1: 12)"),
    ParamSpec("eta1_mps2", _G.eta1_mps2, "translational reaching gain eta1 (m/s^2), > 0"),
    ParamSpec("eta2_radps2", _G.eta2_radps2, "attitude reaching gain eta2 (rad/s^2), > 0"),
    ParamSpec("d_v_mps2", _G.d_v_mps2, "bound D_v of the translational disturbance (m/s^2), >= 0"),
    ParamSpec("d_omega_radps2", _G.d_omega_radps2, "bound D_omega of the rotational disturbance (rad/s^2), >= 0"),
    ParamSpec("boundary_layer_v_mps", _G.phi1_mps, "boundary layer Phi1 of sat(S1/Phi1) (m/s), > 0"),
    ParamSpec("boundary_layer_omega_radps", _G.phi2_radps, "boundary layer Phi2 of sat(S2/Phi2) (rad/s), > 0"),
    ParamSpec("approach_speed_mps", _G.approach_speed_mps, "saturation level of (k1+c1) e1 far from the path (m/s)"),
    ParamSpec("max_tilt_deg", math.degrees(VehicleParams().max_tilt_rad), "tilt limit of the thrust (deg), (0, 90)"),
    ParamSpec("lockstep", True, "answer each state k with one command k (sim lockstep); false: real-time timer"),
    ParamSpec("require_reference", True, "in lockstep, do not answer before a reference arrives"),
    ParamSpec("state_timeout_s", 0.5, "real-time mode: a state older than this makes the controller hold (s)"),
    ParamSpec("landing_speed_mps", 0.5, "descent speed to touchdown after a trajectory ending in LANDING (m/s)"),
    ParamSpec("start_from_vehicle", False, "start the reference clock at the time on 'reference_start' (the MAVLink "
              "bridge, once its vehicle flies the reference); false: at the first state answered"),
    ParamSpec("status_rate_hz", 2.0, "rate of /drone_<i>/mission_status (Hz), > 0"),
    *(ParamSpec(f"pid_{name}", float(getattr(_P, name)), f"PID baseline (method 'pid'): {text}, > 0")
      for name, text in _PID_GAINS),
)
PARAMETER_NAMES = frozenset(p.name for p in PARAMETERS)


@dataclass(frozen=True)
class ControllerSettings:
    """Validated settings built from the parameters."""

    method: Method
    smc: SmcConfig
    pid: PidConfig
    runtime: RuntimeConfig
    status_rate_hz: float

    def make_controller(self) -> SmcController | PidController:
        """A fresh controller of the chosen method."""
        return SmcController(self.smc) if self.method is Method.SMC else PidController(self.pid)


E = TypeVar("E", Method, Switching, FeedForward)


def _enum(cls: type[E], name: str, value: object) -> E:
    try:
        return cls(str(value))
    except ValueError as exc:
        allowed = ", ".join(repr(m.value) for m in cls)
        raise ControllerConfigError(f"parameter {name}={value!r} must be one of {allowed}") from exc


def _float(values: Mapping[str, ParamValue], name: str) -> float:
    value = values[name]
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ControllerConfigError(f"parameter {name}={value!r} must be a number")
    return float(value)


def build_settings(values: Mapping[str, ParamValue], vehicle: VehicleParams | None = None) -> ControllerSettings:
    """Validated settings from parameter values (missing names take their defaults)."""
    unknown = set(values) - PARAMETER_NAMES
    if unknown:
        raise ControllerConfigError(f"unknown controller parameter(s) {sorted(unknown)}")
    merged: dict[str, ParamValue] = {p.name: p.default for p in PARAMETERS}
    merged.update(values)
    veh = VehicleParams() if vehicle is None else vehicle
    method = _enum(Method, "method", merged["method"])
    switching = _enum(Switching, "switching", merged["switching"])
    feedforward = _enum(FeedForward, "feedforward", merged["feedforward"])
    tilt_deg = _float(merged, "max_tilt_deg")
    if not 0.0 < tilt_deg < 90.0:
        raise ControllerConfigError(f"parameter max_tilt_deg={tilt_deg!r} must be in (0, 90)")
    rate = _float(merged, "control_rate_hz")
    status_rate = _float(merged, "status_rate_hz")
    if not (math.isfinite(status_rate) and status_rate > 0.0):
        raise ControllerConfigError(f"parameter status_rate_hz={status_rate!r} must be > 0")
    gains = SmcGains(
        c1=_float(merged, "c1"), k1=_float(merged, "k1"), k2=_float(merged, "k2"),
        c2=_float(merged, "c2"), k3=_float(merged, "k3"), k4=_float(merged, "k4"),
        eta1_mps2=_float(merged, "eta1_mps2"), eta2_radps2=_float(merged, "eta2_radps2"),
        d_v_mps2=_float(merged, "d_v_mps2"), d_omega_radps2=_float(merged, "d_omega_radps2"),
        phi1_mps=_float(merged, "boundary_layer_v_mps"), phi2_radps=_float(merged, "boundary_layer_omega_radps"),
        approach_speed_mps=_float(merged, "approach_speed_mps"),
    )
    limits = ControllerLimits.from_vehicle(veh, max_tilt_rad=math.radians(tilt_deg))
    smc = SmcConfig(gains=gains, switching=switching, limits=limits, vehicle=veh, control_rate_hz=rate,
                    feedforward=feedforward)
    pid_values = {name: _float(merged, f"pid_{name}") for name, _ in _PID_GAINS}
    for name, value in pid_values.items():
        if not (math.isfinite(value) and value > 0.0):
            raise ControllerConfigError(f"parameter pid_{name}={value!r} must be > 0")
    pid_gains = PidGains(**pid_values)
    pid = PidConfig(gains=pid_gains, limits=limits, vehicle=veh, control_rate_hz=rate)
    runtime = RuntimeConfig(
        lockstep=bool(merged["lockstep"]), require_reference=bool(merged["require_reference"]),
        state_timeout_s=_float(merged, "state_timeout_s"), landing_speed_mps=_float(merged, "landing_speed_mps"),
        start_from_vehicle=bool(merged["start_from_vehicle"]),
    )
    return ControllerSettings(method=method, smc=smc, pid=pid, runtime=runtime, status_rate_hz=status_rate)

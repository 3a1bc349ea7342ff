"""Parameters of ``sim_node`` without ROS: their names, defaults, descriptions,
and the conversion of their values to the core configs (validated).

Names: ``n_drones``, ``control_rate_hz``, ``integration_rate_hz``,
``initial_positions`` (flat x, y, z per drone; default and []: a line south of
the field at y = -10 m, 6 m apart, centred on x = 15 m like the formation's
lanes), ``initial_yaw`` (one for all or one per drone; default 0), ``lockstep``, ``resend_period_s``,
``command_timeout_s``, ``lockstep_drone_timeout_s``, ``state_transport``
(drone | fleet | both), ``wait_for_subscribers`` and ``wait_for_subscribers_timeout_s``
(the start gate, see :class:`SimNodeConfig`), ``touchdown_speed_mps``, ``seed``, ``vehicle_file``
(YAML, see :func:`agri_common.vehicle.load_vehicle`), then one
``vehicle.<field>`` per VehicleParams field (defaults from the file when given,
else the VehicleParams defaults) and one ``disturbance.<field>`` per
DisturbanceConfig field except the seed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from enum import Enum
from typing import Any

import numpy as np

from agri_common.errors import VehicleParamsError
from agri_common.types import FloatArray
from agri_common.vehicle import VehicleParams, vehicle_from_dict
from agri_sim.disturbance import DisturbanceConfig
from agri_sim.errors import SimConfigError
from agri_sim.fleet import SimConfig
from agri_sim.mission import MissionSpec, default_homes_m

VEHICLE_PREFIX = "vehicle."
DISTURBANCE_PREFIX = "disturbance."


class StateTransport(Enum):
    """Which state topics the sim publishes."""

    DRONE = "drone"
    FLEET = "fleet"
    BOTH = "both"


@dataclass(frozen=True)
class ParamSpec:
    """One ROS parameter: name, default (its type is the parameter type), description."""

    name: str
    default: Any
    description: str


@dataclass(frozen=True)
class SimNodeConfig:
    """Everything sim_node needs, validated."""

    n_drones: int
    vehicle: VehicleParams
    disturbance: DisturbanceConfig
    sim: SimConfig
    initial_positions_m: FloatArray
    initial_yaw_rad: FloatArray
    lockstep: bool
    resend_period_s: float
    command_timeout_s: float
    lockstep_drone_timeout_s: float
    state_transport: StateTransport
    wait_for_subscribers: tuple[str, ...] = ()
    """Start gate: node names (``name`` or ``/ns/name``) that must subscribe to every state topic
    before the sim publishes state 0 and starts its clock: a recorder or a test watcher then sees
    the run from its first step, however late DDS discovery matches it."""
    wait_for_subscribers_timeout_s: float = 30.0
    """The gate opens anyway after this long (wall s), with a warning; 0 waits for ever."""
    max_real_time_factor: float = 0.0
    """Lockstep: at most this many sim seconds per wall second (a run to watch live, or a test that
    must act mid-mission); 0: as fast as the controllers answer. Real-time mode runs at 1 anyway."""


START_GATE_PARAM = "wait_for_subscribers"
"""String-array parameter of the start gate (declared by type: its default is empty)."""

BASE_SPECS = (
    ParamSpec("n_drones", 5, "number of drones, namespaces /drone_0 .. /drone_<n-1>"),
    ParamSpec("control_rate_hz", 100.0, "control (state/command) rate, Hz"),
    ParamSpec("integration_rate_hz", 1000.0, "RK4 rate, Hz; an integer multiple of control_rate_hz"),
    ParamSpec("lockstep", True, "advance only when every drone's step-k command arrived (else wall clock)"),
    ParamSpec("resend_period_s", 0.2, "lockstep: republish state k this often while waiting (wall s)"),
    ParamSpec("command_timeout_s", 0.5, "real-time: a drone with no command this long holds (wall s)"),
    ParamSpec("lockstep_drone_timeout_s", 0.5, "lockstep: a drone silent this long at a step is lost (0: never)"),
    ParamSpec("state_transport", "both", "state topics: drone (/drone_<i>/state), fleet (/fleet/state) or both"),
    ParamSpec("wait_for_subscribers_timeout_s", 30.0,
              "start gate: open after this long even if a wait_for_subscribers node is missing (wall s; 0: never)"),
    ParamSpec("max_real_time_factor", 0.0,
              "lockstep: at most this many sim seconds per wall second (0: as fast as the controllers answer)"),
    ParamSpec("touchdown_speed_mps", 1.0, "ground contact at or below this speed is a landing (m/s)"),
    ParamSpec("seed", 0, "seed of every random disturbance"),
    ParamSpec("vehicle_file", "", "vehicle YAML (agri_common.vehicle.load_vehicle); '' for the defaults"),
)


def _ros_default(value: Any) -> Any:
    if isinstance(value, tuple):
        return [float(v) for v in value]
    if isinstance(value, bool | str):
        return value
    if isinstance(value, int):
        return value
    return float(value)


def parameter_specs(vehicle: VehicleParams, n_drones: int) -> list[ParamSpec]:
    """All parameters; ``vehicle`` gives the ``vehicle.*`` defaults (from the file when given),
    ``n_drones`` the default initial positions (a line at y = -10 m)."""
    specs = list(BASE_SPECS)
    homes = default_homes_m(max(n_drones, 1), MissionSpec())
    specs.append(ParamSpec("initial_positions", [float(v) for v in homes.reshape(-1)],
                           "flat ENU x, y, z (m) per drone; default: a line at y = -10 m, 6 m apart"))
    specs.append(ParamSpec("initial_yaw", [0.0], "initial yaw (rad): one value for all, or one per drone"))
    for f in fields(VehicleParams):
        specs.append(ParamSpec(VEHICLE_PREFIX + f.name, _ros_default(getattr(vehicle, f.name)),
                               f"VehicleParams.{f.name} (see agri_common.vehicle)"))
    base = DisturbanceConfig()
    for f in fields(DisturbanceConfig):
        if f.name != "seed":
            specs.append(ParamSpec(DISTURBANCE_PREFIX + f.name, _ros_default(getattr(base, f.name)),
                                   f"DisturbanceConfig.{f.name} (see agri_sim.disturbance)"))
    return specs


def _number(values: Mapping[str, Any], name: str) -> float:
    v = values[name]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise SimConfigError(f"parameter {name}={v!r} must be a finite number")
    return float(v)


def build_config(values: Mapping[str, Any]) -> SimNodeConfig:
    """Validated config from parameter values (every name of :func:`parameter_specs`)."""
    n = values["n_drones"]
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise SimConfigError(f"parameter n_drones={n!r} must be an integer >= 1")
    vdict = {k[len(VEHICLE_PREFIX):]: v for k, v in values.items() if k.startswith(VEHICLE_PREFIX)}
    try:
        vehicle = vehicle_from_dict(vdict, "sim_node parameters")
    except VehicleParamsError as exc:
        raise SimConfigError(str(exc)) from exc
    ddict: dict[str, Any] = {k[len(DISTURBANCE_PREFIX):]: v for k, v in values.items()
                             if k.startswith(DISTURBANCE_PREFIX)}
    for key in ("gust_duration_s", "gust_gap_s"):
        if key in ddict:
            ddict[key] = tuple(ddict[key])
    seed = values["seed"]
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SimConfigError(f"parameter seed={seed!r} must be an integer >= 0")
    try:
        disturbance = DisturbanceConfig(**ddict, seed=seed)
    except TypeError as exc:
        raise SimConfigError(f"disturbance parameters: {exc}") from exc
    sim = SimConfig(control_rate_hz=_number(values, "control_rate_hz"),
                    integration_rate_hz=_number(values, "integration_rate_hz"),
                    touchdown_speed_mps=_number(values, "touchdown_speed_mps"))
    flat = [float(v) for v in values["initial_positions"]]
    if not flat:
        pos = default_homes_m(n, MissionSpec())
    elif len(flat) != 3 * n or not all(math.isfinite(v) for v in flat):
        raise SimConfigError(f"parameter initial_positions needs {3 * n} finite numbers (x, y, z per drone), "
                             f"got {len(flat)}")
    else:
        pos = np.asarray(flat).reshape(n, 3)
    if np.any(pos[:, 2] < 0.0):
        raise SimConfigError("parameter initial_positions: a drone starts below the ground (z < 0)")
    yaws = [float(v) for v in values["initial_yaw"]]
    if len(yaws) in (0, 1):
        yaw = np.full(n, yaws[0] if yaws else 0.0)
    elif len(yaws) == n:
        yaw = np.asarray(yaws)
    else:
        raise SimConfigError(f"parameter initial_yaw needs 0, 1 or {n} values, got {len(yaws)}")
    if not np.all(np.isfinite(yaw)):
        raise SimConfigError("parameter initial_yaw must be finite")
    timeouts = {}
    for name in ("resend_period_s", "command_timeout_s"):
        timeouts[name] = _number(values, name)
        if timeouts[name] <= 0.0:
            raise SimConfigError(f"parameter {name}={timeouts[name]!r} must be > 0")
    lost_s = _number(values, "lockstep_drone_timeout_s")
    if lost_s < 0.0:
        raise SimConfigError(f"parameter lockstep_drone_timeout_s={lost_s!r} must be >= 0 (0 disables)")
    try:
        transport = StateTransport(values["state_transport"])
    except ValueError as exc:
        raise SimConfigError(
            f"parameter state_transport={values['state_transport']!r} must be one of drone, fleet, both"
        ) from exc
    gate_names = tuple(str(v) for v in values.get(START_GATE_PARAM) or ())
    if any(not name.strip("/") for name in gate_names):
        raise SimConfigError(f"parameter {START_GATE_PARAM}={list(gate_names)!r}: node names must not be empty")
    gate_timeout_s = _number(values, "wait_for_subscribers_timeout_s")
    if gate_timeout_s < 0.0:
        raise SimConfigError(f"parameter wait_for_subscribers_timeout_s={gate_timeout_s!r} must be >= 0 (0: never)")
    max_rtf = _number(values, "max_real_time_factor")
    if max_rtf < 0.0:
        raise SimConfigError(f"parameter max_real_time_factor={max_rtf!r} must be >= 0 (0: no limit)")
    if max_rtf > 0.0 and not bool(values["lockstep"]):
        raise SimConfigError("parameter max_real_time_factor applies to lockstep only (lockstep:=false runs in "
                             "real time); leave it 0")
    return SimNodeConfig(
        n_drones=n, vehicle=vehicle, disturbance=disturbance, sim=sim, initial_positions_m=pos,
        initial_yaw_rad=yaw, lockstep=bool(values["lockstep"]), resend_period_s=timeouts["resend_period_s"],
        command_timeout_s=timeouts["command_timeout_s"], lockstep_drone_timeout_s=lost_s,
        state_transport=transport, wait_for_subscribers=gate_names, wait_for_subscribers_timeout_s=gate_timeout_s,
        max_real_time_factor=max_rtf,
    )


def missing_subscribers(wanted: tuple[str, ...], subscribers: Mapping[str, list[tuple[str, str]]]) -> list[str]:
    """The start gate's test: the ``wanted`` node names not yet subscribed to every topic.

    ``subscribers`` maps each state topic to its subscribers' (namespace, name). A wanted
    name with a slash is matched against the fully qualified ``/ns/name``, else the name."""

    def fqn(ns: str, name: str) -> str:
        return f"{ns.rstrip('/')}/{name}"

    missing = []
    for want in wanted:
        slash = "/" in want
        target = "/" + want.lstrip("/") if slash else want
        for subs in subscribers.values():
            names = {fqn(ns, n) if slash else n for ns, n in subs}
            if target not in names:
                missing.append(want)
                break
    return missing

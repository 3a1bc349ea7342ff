"""Physical parameters of a spraying multirotor, shared by the simulator, the
controllers and the MAVLink bridge (hover-thrust normalisation).

Defaults describe a 16 L-class spraying multirotor of the HaoYing X9 Plus kind
(the paper's field-test aircraft, whose published figures are a 16 L tank and a
take-off weight of about 40 kg):

- dry mass 24 kg (frame, motors, two smart batteries), 16 L tank of a water-based
  solution (1.0 kg/L), so 40 kg at take-off and 24 kg empty: inside the 20-40 kg
  class the project targets;
- inertia diag(2.0, 2.0, 3.5) kg m^2 dry, as in the prototype of the paper notes;
  the liquid sits at the centre of gravity in a compact tank, modelled as adding
  ``tank_inertia_per_kg_m2`` per kg of liquid;
- arm length 0.9 m (1.8 m motor-to-motor diagonal); total maximum thrust 800 N
  (a thrust-to-weight ratio of 2 at full tank), roll/pitch moment limit
  120 N m: in hover each of four rotor groups carries about 98 N, and on a
  0.9 m arm at 45 deg (0.64 m lever) moving two groups by +-47 N (half the
  hover thrust, keeping collective margin) gives 4 * 47 * 0.64 = 120 N m;
  with the full-tank J_x = 2.32 kg m^2 that is 52 rad/s^2, the +-50 rad/s^2 the
  paper notes show the attitude SMC needs. Yaw moment limit 30 N m (rotor drag
  torque is a small fraction of thrust torque);
- quadratic drag 0.5 N/(m/s)^2 horizontally (rho/2 * Cd * A with A about 0.8 m^2),
  0.8 vertically (the tank and booms present more area from above);
- spray flow 2.69 L/min: the default scenario sprays 40 % of the payload over the
  paper's mission (the simulator issue). The mission is the formation's default
  plan of the paper's simulation field (234 s); its valve is open 142.8 s per
  drone on average (133-151 s), and 0.40 x 16 L / 142.8 s = 2.69 L/min
  (``agri_sim.spray`` computes it, ``agri_sim`` tests recompute it from the
  formation's output and fly it). Over a 6 m swath at 4 m/s that is 19 L/ha,
  inside the 10-30 L/ha usual for drone spraying;
- maximum tilt 35 deg;
- motor lag off by default (``motor_time_constant_s = 0``); 0.03-0.05 s is
  typical of 30-inch propellers with FOC ESCs when the option is wanted.

A vehicle YAML file (:func:`load_vehicle`) is a mapping of these field names,
optionally under a top-level ``vehicle:`` key; unknown keys are refused::

    vehicle:
      dry_mass_kg: 24.0
      inertia_dry_kgm2: [2.0, 2.0, 3.5]
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from agri_common.errors import VehicleParamsError
from agri_common.types import GRAVITY_MPS2, FloatArray

DEFAULT_MISSION_VALVE_OPEN_S = 142.8
"""Mean valve-open time per drone of the default mission (s), which sets the default flow."""


def _arr(values: tuple[float, float, float]) -> FloatArray:
    return np.asarray(values, dtype=np.float64)


@dataclass(frozen=True)
class VehicleParams:
    """Parameters of one spraying multirotor (SI units; body FLU axes)."""

    dry_mass_kg: float = 24.0
    tank_volume_l: float = 16.0
    liquid_density_kg_per_l: float = 1.0
    initial_fill_fraction: float = 1.0
    inertia_dry_kgm2: tuple[float, float, float] = (2.0, 2.0, 3.5)
    tank_inertia_per_kg_m2: tuple[float, float, float] = (0.02, 0.02, 0.01)
    arm_length_m: float = 0.9
    max_thrust_n: float = 800.0
    min_thrust_n: float = 0.0
    max_moment_nm: tuple[float, float, float] = (120.0, 120.0, 30.0)
    drag_coeff_n_per_mps2: tuple[float, float, float] = (0.5, 0.5, 0.8)
    spray_flow_l_per_min: float = 2.69
    motor_time_constant_s: float = 0.0
    max_tilt_rad: float = math.radians(35.0)
    spray_radius_m: float = 3.0

    def __post_init__(self) -> None:
        checks = {
            "dry_mass_kg": self.dry_mass_kg > 0,
            "tank_volume_l": self.tank_volume_l >= 0,
            "liquid_density_kg_per_l": self.liquid_density_kg_per_l > 0,
            "initial_fill_fraction": 0.0 <= self.initial_fill_fraction <= 1.0,
            "arm_length_m": self.arm_length_m > 0,
            "max_thrust_n": self.max_thrust_n > 0,
            "min_thrust_n": 0.0 <= self.min_thrust_n < self.max_thrust_n,
            "spray_flow_l_per_min": self.spray_flow_l_per_min >= 0,
            "motor_time_constant_s": self.motor_time_constant_s >= 0,
            "max_tilt_rad": 0.0 < self.max_tilt_rad < math.pi / 2,
            "spray_radius_m": self.spray_radius_m > 0,
        }
        for name, ok in checks.items():
            value = getattr(self, name)
            if not (ok and math.isfinite(value)):
                raise VehicleParamsError(f"vehicle parameter {name}={value!r} is not physical")
        for name in ("inertia_dry_kgm2", "tank_inertia_per_kg_m2", "max_moment_nm", "drag_coeff_n_per_mps2"):
            vals = tuple(float(v) for v in getattr(self, name))
            if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
                raise VehicleParamsError(f"vehicle parameter {name}={vals!r} must be 3 finite numbers")
            strictly_positive = name in ("inertia_dry_kgm2", "max_moment_nm")
            if any((v <= 0) if strictly_positive else (v < 0) for v in vals):
                raise VehicleParamsError(f"vehicle parameter {name}={vals!r} is not physical")
            object.__setattr__(self, name, vals)
        if self.max_thrust_n <= self.full_mass_kg * GRAVITY_MPS2:
            raise VehicleParamsError(
                f"max_thrust_n={self.max_thrust_n} cannot hover the full mass {self.full_mass_kg} kg"
            )

    @property
    def full_mass_kg(self) -> float:
        """Take-off mass with the initial fill (kg)."""
        return self.dry_mass_kg + self.initial_liquid_kg

    @property
    def initial_liquid_kg(self) -> float:
        """Liquid mass at take-off (kg)."""
        return self.tank_volume_l * self.initial_fill_fraction * self.liquid_density_kg_per_l

    @property
    def initial_tank_l(self) -> float:
        """Liquid volume at take-off (L)."""
        return self.tank_volume_l * self.initial_fill_fraction

    def mass_kg(self, tank_l: float) -> float:
        """Total mass with ``tank_l`` litres of liquid (kg)."""
        return self.dry_mass_kg + max(tank_l, 0.0) * self.liquid_density_kg_per_l

    def inertia_kgm2(self, tank_l: float) -> FloatArray:
        """Diagonal of J with ``tank_l`` litres of liquid (kg m^2)."""
        liquid_kg = max(tank_l, 0.0) * self.liquid_density_kg_per_l
        return _arr(self.inertia_dry_kgm2) + liquid_kg * _arr(self.tank_inertia_per_kg_m2)

    def hover_thrust_n(self, tank_l: float) -> float:
        """Thrust that balances gravity with ``tank_l`` litres aboard (N)."""
        return self.mass_kg(tank_l) * GRAVITY_MPS2


def vehicle_from_dict(data: Any, source: str = "<memory>") -> VehicleParams:
    """VehicleParams from a mapping of field names (``vehicle:`` wrapper allowed).

    Raises VehicleParamsError naming ``source`` and the problem (unknown key,
    wrong type, non-physical value).
    """
    if isinstance(data, dict) and set(data) == {"vehicle"}:
        data = data["vehicle"]
    if not isinstance(data, dict):
        raise VehicleParamsError(f"{source}: a vehicle description must be a mapping, got {type(data).__name__}")
    known = {f.name: f for f in fields(VehicleParams)}
    unknown = sorted(set(map(str, data)) - set(known))
    if unknown:
        raise VehicleParamsError(f"{source}: unknown vehicle parameter(s) {unknown}; known: {sorted(known)}")
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        is_vec = str(known[key].type).startswith("tuple")
        try:
            if is_vec:
                if not isinstance(value, list | tuple) or len(value) != 3:
                    raise TypeError("needs 3 numbers")
                kwargs[key] = tuple(float(v) for v in value)
            else:
                if isinstance(value, bool) or not isinstance(value, int | float):
                    raise TypeError("needs a number")
                kwargs[key] = float(value)
        except (TypeError, ValueError) as exc:
            raise VehicleParamsError(f"{source}: vehicle parameter {key}={value!r}: {exc}") from exc
    try:
        return VehicleParams(**kwargs)
    except VehicleParamsError as exc:
        raise VehicleParamsError(f"{source}: {exc}") from exc


def load_vehicle(path: str | Path) -> VehicleParams:
    """Load a vehicle YAML file (see the module doc)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise VehicleParamsError(f"{p}: cannot read vehicle file: {exc.strerror}") from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise VehicleParamsError(f"{p}: not valid YAML: {exc}") from exc
    return vehicle_from_dict(data, str(p))

"""Per-drone state, reference and command value types, shared by the simulator,
the controllers and the MAVLink bridge.

Frames: ENU world frame (x east, y north, z up) and FLU body frame. Attitude is
ZYX Euler (roll phi, pitch theta, yaw psi) of the body FLU frame relative to ENU.
Units are in every name: _m, _mps, _mps2, _rad, _radps, _n, _nm, _kg, _s.

A controller is any object with ``update(t_s, state, reference) -> ControlCommand``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]
UInt8Array = npt.NDArray[np.uint8]
IntArray = npt.NDArray[np.integer[Any]]

GRAVITY_MPS2 = 9.80665


def _vec3(v: object, name: str) -> FloatArray:
    a = np.asarray(v, dtype=np.float64).reshape(-1)
    if a.shape != (3,):
        raise ValueError(f"{name} must have 3 components, got shape {a.shape}")
    return a


class Phase(IntEnum):
    """Mission phase of a reference sample (values match agri_msgs constants)."""

    IDLE = 0
    TAKEOFF = 1
    TRANSIT = 2
    SPRAY = 3
    TURN = 4
    RETURN = 5
    LANDING = 6
    LANDED = 7
    HOLD = 8
    FAULT = 9


@dataclass(frozen=True)
class DroneStateCore:
    """Rigid-body state of one drone (ENU/FLU, SI)."""

    position_m: FloatArray
    velocity_mps: FloatArray
    attitude_rad: FloatArray  # roll, pitch, yaw (ZYX Euler)
    body_rate_radps: FloatArray  # p, q, r about FLU axes
    mass_kg: float
    tank_l: float = 0.0
    spraying: bool = False
    landed: bool = False
    holding: bool = False

    def __post_init__(self) -> None:
        for name in ("position_m", "velocity_mps", "attitude_rad", "body_rate_radps"):
            object.__setattr__(self, name, _vec3(getattr(self, name), name))
        if not self.mass_kg > 0.0:
            raise ValueError(f"mass_kg must be > 0, got {self.mass_kg}")


@dataclass(frozen=True)
class ReferencePoint:
    """Reference for one drone at one instant (ENU, SI)."""

    position_m: FloatArray
    velocity_mps: FloatArray = field(default_factory=lambda: np.zeros(3))
    acceleration_mps2: FloatArray = field(default_factory=lambda: np.zeros(3))
    yaw_rad: float = 0.0
    yaw_rate_radps: float = 0.0
    spray: bool = False
    phase: Phase = Phase.IDLE

    def __post_init__(self) -> None:
        for name in ("position_m", "velocity_mps", "acceleration_mps2"):
            object.__setattr__(self, name, _vec3(getattr(self, name), name))


@dataclass(frozen=True)
class ControlCommand:
    """Output of a controller for one drone (ENU/FLU, SI).

    ``thrust_world_n`` is the desired thrust vector (gravity compensation included);
    ``collective_thrust_n`` its magnitude along body +z as applied;
    ``moment_body_nm`` the body torque J*Gamma; ``attitude_setpoint_rad`` the
    roll/pitch/yaw set-point the attitude loop tracks.
    """

    thrust_world_n: FloatArray
    collective_thrust_n: float
    moment_body_nm: FloatArray
    attitude_setpoint_rad: FloatArray
    spray: bool = False
    hold: bool = False

    def __post_init__(self) -> None:
        for name in ("thrust_world_n", "moment_body_nm", "attitude_setpoint_rad"):
            object.__setattr__(self, name, _vec3(getattr(self, name), name))


class Controller(Protocol):
    """The controller interface: SMC and the PID baseline are swappable."""

    def update(self, t_s: float, state: DroneStateCore, reference: ReferencePoint) -> ControlCommand:
        """Return the command for this control step."""
        ...

    def reset(self) -> None:
        """Forget internal state (filters, integrators, previous set-points)."""
        ...

"""Setpoints the bridge streams, built from core commands and references (NED/FRD inside).

- :func:`position_target` : SET_POSITION_TARGET_LOCAL_NED (MAV_FRAME_LOCAL_NED)
  with position, velocity, acceleration and yaw from a reference sample;
- :func:`hold_target` : the failsafe hold, a zero-velocity position target at the
  current position (ArduPilot and PX4 both brake to it);
- :func:`brake_target` : a zero-velocity target without a position, the best effort while the
  link is down (the vehicle brakes where it is, not at a position the bridge saw seconds ago);
- :func:`attitude_target` : SET_ATTITUDE_TARGET with the SMC attitude set-point
  as a quaternion and the collective thrust normalised so that hover is
  ``hover_thrust`` (thrust_norm = hover_thrust * T / (m g)), body rates ignored.

type_mask bits (MAVLink POSITION_TARGET_TYPEMASK): 1 x, 2 y, 4 z, 8 vx, 16 vy,
32 vz, 64 ax, 128 ay, 256 az, 512 force, 1024 yaw, 2048 yaw rate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agri_common.types import GRAVITY_MPS2, ControlCommand, FloatArray, ReferencePoint
from agri_mavlink_bridge.config import BridgeConfig, SprayActuator
from agri_mavlink_bridge.frames import enu_to_ned, euler_enu_to_ned, euler_to_quaternion_wxyz, yaw_enu_to_ned

MAV_FRAME_LOCAL_NED = 1
MASK_IGNORE_POSITION = 0x007
MASK_IGNORE_VELOCITY = 0x038
MASK_IGNORE_ACCELERATION = 0x1C0
MASK_FORCE = 0x200
MASK_IGNORE_YAW = 0x400
MASK_IGNORE_YAW_RATE = 0x800
MASK_POSITION_VELOCITY_ACCEL_YAW = MASK_IGNORE_YAW_RATE
"""Full reference: position, velocity, acceleration feed-forward and yaw (2048)."""
MASK_POSITION_VELOCITY_YAW = MASK_IGNORE_ACCELERATION | MASK_IGNORE_YAW_RATE
"""Hold: position with zero velocity and yaw (2496)."""
MASK_POSITION_ONLY = MASK_IGNORE_VELOCITY | MASK_IGNORE_ACCELERATION | MASK_IGNORE_YAW | MASK_IGNORE_YAW_RATE
"""Position only (3576, as the reference tlog)."""
MASK_VELOCITY_ONLY = MASK_IGNORE_POSITION | MASK_IGNORE_ACCELERATION | MASK_IGNORE_YAW | MASK_IGNORE_YAW_RATE
"""Velocity only (3527, as the reference tlog)."""
ATTITUDE_MASK_IGNORE_BODY_RATES = 0x07
"""SET_ATTITUDE_TARGET type_mask: ignore roll, pitch and yaw rate, use attitude and thrust (7)."""

MAV_CMD_DO_SET_SERVO = 183
MAV_CMD_DO_SET_RELAY = 181


@dataclass(frozen=True)
class PositionTarget:
    """SET_POSITION_TARGET_LOCAL_NED content (NED, SI)."""

    type_mask: int
    position_ned_m: FloatArray
    velocity_ned_mps: FloatArray
    acceleration_ned_mps2: FloatArray
    yaw_ned_rad: float
    yaw_rate_ned_radps: float = 0.0
    is_hold: bool = False


@dataclass(frozen=True)
class AttitudeTarget:
    """SET_ATTITUDE_TARGET content: quaternion (w, x, y, z) of FRD w.r.t. NED, thrust in [0, 1]."""

    q_wxyz: FloatArray
    thrust: float
    type_mask: int = ATTITUDE_MASK_IGNORE_BODY_RATES


Setpoint = PositionTarget | AttitudeTarget


@dataclass(frozen=True)
class CommandLong:
    """A COMMAND_LONG to send: command id and its seven parameters."""

    command: int
    params: tuple[float, float, float, float, float, float, float]


def position_target(ref: ReferencePoint, offset_enu_m: FloatArray | None = None) -> PositionTarget:
    """Position target following a reference sample (field ENU in, vehicle NED out: the field-frame position
    less ``offset_enu_m``, where the vehicle's local origin lies in the field frame; None: the same origin)."""
    pos = ref.position_m if offset_enu_m is None else ref.position_m - offset_enu_m
    return PositionTarget(
        type_mask=MASK_POSITION_VELOCITY_ACCEL_YAW,
        position_ned_m=enu_to_ned(pos), velocity_ned_mps=enu_to_ned(ref.velocity_mps),
        acceleration_ned_mps2=enu_to_ned(ref.acceleration_mps2), yaw_ned_rad=yaw_enu_to_ned(ref.yaw_rad),
        yaw_rate_ned_radps=-ref.yaw_rate_radps,
    )


def brake_target() -> PositionTarget:
    """Zero velocity, position, acceleration and yaw ignored (type_mask 3527): the vehicle brakes to a stop
    where it is. What the bridge sends, best effort, while its link is down: the last position it has is
    stale by then (the link counts as lost 1.5 s after the last HEARTBEAT), and a hold there would fly the
    vehicle back along its path, into the drone following it."""
    z = np.zeros(3)
    return PositionTarget(type_mask=MASK_VELOCITY_ONLY, position_ned_m=z, velocity_ned_mps=z,
                          acceleration_ned_mps2=z, yaw_ned_rad=0.0, is_hold=True)


def hold_target(position_enu_m: FloatArray, yaw_enu_rad: float,
                offset_enu_m: FloatArray | None = None) -> PositionTarget:
    """Zero-velocity position target at the field-frame ``position_enu_m`` keeping the heading (``offset_enu_m``
    as in :func:`position_target`)."""
    pos = position_enu_m if offset_enu_m is None else np.asarray(position_enu_m) - offset_enu_m
    return PositionTarget(
        type_mask=MASK_POSITION_VELOCITY_YAW, position_ned_m=enu_to_ned(pos),
        velocity_ned_mps=np.zeros(3), acceleration_ned_mps2=np.zeros(3),
        yaw_ned_rad=yaw_enu_to_ned(yaw_enu_rad), is_hold=True,
    )


def normalised_thrust(collective_thrust_n: float, mass_kg: float, hover_thrust: float) -> float:
    """Collective thrust (N) to [0, 1], with hover (m g) mapped to ``hover_thrust``."""
    value = hover_thrust * collective_thrust_n / (mass_kg * GRAVITY_MPS2)
    return float(np.clip(value, 0.0, 1.0))


def attitude_target(cmd: ControlCommand, config: BridgeConfig) -> AttitudeTarget:
    """Attitude target from an SMC command (ENU/FLU Euler set-point in, FRD/NED quaternion out)."""
    q = euler_to_quaternion_wxyz(euler_enu_to_ned(cmd.attitude_setpoint_rad))
    return AttitudeTarget(q_wxyz=q, thrust=normalised_thrust(cmd.collective_thrust_n, config.mass_kg,
                                                             config.hover_thrust))


def spray_command(config: BridgeConfig, on: bool) -> CommandLong:
    """MAV_CMD_DO_SET_SERVO (servo channel, PWM) or MAV_CMD_DO_SET_RELAY (relay instance = channel, 1/0)."""
    if config.spray_actuator is SprayActuator.SERVO:
        pwm = config.spray_pwm_on_us if on else config.spray_pwm_off_us
        return CommandLong(MAV_CMD_DO_SET_SERVO, (float(config.spray_channel), float(pwm), 0, 0, 0, 0, 0))
    return CommandLong(MAV_CMD_DO_SET_RELAY, (float(config.spray_channel), 1.0 if on else 0.0, 0, 0, 0, 0, 0))

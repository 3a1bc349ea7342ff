"""GUIDED targets of the simulated ArduCopter: MAVLink set-point messages -> inner-loop targets (pure).

- :func:`position_target_from_msg`: SET_POSITION_TARGET_LOCAL_NED (NED) by its type_mask: position only
  (ModeGuided "Pos", never times out), position + velocity/acceleration ("PosVelAccel"), velocity /
  acceleration only ("VelAccel");
- :func:`attitude_target_from_msg`: SET_ATTITUDE_TARGET; thrust is a climb rate
  ((thrust - 0.5) * 2 * PILOT_SPEED_UP or _DN) unless GUID_OPTIONS bit 3 makes it a thrust;
- :func:`propagated_target`: a position-velocity target moved along its velocity between updates, and
  frozen where that left it at GUID_TIMEOUT; an attitude target levelled at GUID_TIMEOUT;
- :func:`braking_target`: after GUID_TIMEOUT on a velocity target, a raised-cosine stop
  v0 (1 + cos(pi tau / T)) / 2 with peak deceleration ``decel_mps2`` (T = pi v0 / (2 a)), then a hold.
  ArduPilot shapes the stop with jerk and acceleration limits; with a = 0.75 WPNAV_ACCEL the stop
  from 2 m/s takes 1.68 m and 1.7 s, as the recording (about 1.5 m, at rest 1.7 s after the timeout).
"""

from __future__ import annotations

import math
from enum import Enum
from typing import Any

import numpy as np

from agri_common.types import FloatArray
from agri_mavlink_bridge.frames import euler_ned_to_enu, ned_to_enu, quaternion_wxyz_to_euler, yaw_ned_to_enu
from agri_sim.mavlink_vehicle_control import GuidedTarget, TargetKind


class Submode(Enum):
    """ArduCopter ModeGuided sub-modes (plus takeoff), and what LAND/RTL do."""

    NONE = "none"
    TAKEOFF = "takeoff"
    POS = "pos"
    VELACCEL = "velaccel"
    POSVELACCEL = "posvelaccel"
    ANGLE = "angle"


def position_target_from_msg(msg: Any, current_enu_m: FloatArray, max_climb_mps: float,
                             max_descent_mps: float,
                             origin_enu_m: FloatArray | None = None) -> tuple[Submode, GuidedTarget]:
    """Sub-mode and target of one SET_POSITION_TARGET_LOCAL_NED (LOCAL_NED frame, from the EKF origin at
    ``origin_enu_m`` in the field frame; None: the field's); the target comes back in the field frame."""
    mask = int(msg.type_mask)
    use_pos, use_vel, use_acc = not mask & 0x7, not mask & 0x38, not mask & 0x1C0
    yaw = math.nan if mask & 0x400 else yaw_ned_to_enu(float(msg.yaw))
    pos = ned_to_enu(np.array([msg.x, msg.y, msg.z])) if use_pos else current_enu_m
    if use_pos and origin_enu_m is not None:
        pos = pos + origin_enu_m
    vel = ned_to_enu(np.array([msg.vx, msg.vy, msg.vz])) if use_vel else np.zeros(3)
    acc = ned_to_enu(np.array([msg.afx, msg.afy, msg.afz])) if use_acc else np.zeros(3)
    if use_pos and not (use_vel or use_acc):
        sub, kind = Submode.POS, TargetKind.POSITION
    elif use_pos:
        sub, kind = Submode.POSVELACCEL, TargetKind.POSITION
    else:
        sub, kind = Submode.VELACCEL, TargetKind.VELOCITY
    return sub, GuidedTarget(kind, position_m=pos, velocity_mps=vel, acceleration_mps2=acc, yaw_rad=yaw,
                             max_climb_mps=max_climb_mps, max_descent_mps=max_descent_mps)


def attitude_target_from_msg(msg: Any, current_yaw_enu_rad: float, up_mps: float, down_mps: float,
                             thrust_as_thrust: bool) -> GuidedTarget:
    """Target of one SET_ATTITUDE_TARGET (attitude ignored when type_mask bit 7 is set)."""
    att = np.array([0.0, 0.0, current_yaw_enu_rad])
    if not int(msg.type_mask) & 0x80:
        att = euler_ned_to_enu(quaternion_wxyz_to_euler(np.array(msg.q, dtype=np.float64)))
    thrust = float(np.clip(msg.thrust, 0.0, 1.0))
    if thrust_as_thrust:
        return GuidedTarget(TargetKind.ATTITUDE, attitude_rad=att, thrust_norm=thrust)
    climb = (thrust - 0.5) * 2.0 * (up_mps if thrust >= 0.5 else down_mps)
    return GuidedTarget(TargetKind.ATTITUDE, attitude_rad=att, climb_rate_mps=climb, max_climb_mps=up_mps,
                        max_descent_mps=down_mps)


def braking_target(elapsed_s: float, p0_enu_m: FloatArray, v0_enu_mps: FloatArray, decel_mps2: float,
                   yaw_rad: float) -> GuidedTarget:
    """Where the stop that began ``elapsed_s`` ago at (p0, v0) is now (horizontal; ENU)."""
    v0 = np.array(v0_enu_mps, dtype=np.float64)
    v0[2] = 0.0
    speed = float(np.linalg.norm(v0))
    if speed < 1e-6 or decel_mps2 <= 0.0:
        return GuidedTarget(TargetKind.POSITION, position_m=p0_enu_m, yaw_rad=yaw_rad)
    u = v0 / speed
    T = math.pi * speed / (2.0 * decel_mps2)
    tau = min(max(elapsed_s, 0.0), T)
    w = math.pi * tau / T
    p = p0_enu_m + u * speed * (tau / 2.0 + T / (2.0 * math.pi) * math.sin(w))
    v = u * speed * 0.5 * (1.0 + math.cos(w))
    acc = -u * speed * math.pi / (2.0 * T) * math.sin(w)
    return GuidedTarget(TargetKind.POSITION, position_m=p, velocity_mps=v, acceleration_mps2=acc, yaw_rad=yaw_rad)


def propagated_target(t: GuidedTarget, submode: Submode, dt_s: float, timeout_s: float) -> GuidedTarget | None:
    """The target ``dt_s`` after it arrived, GUID_TIMEOUT ``timeout_s`` applied, for the sub-modes whose
    target changes with time alone (PosVelAccel, Angle); None for the others.

    ArduPilot's position controller moves a PosVelAccel target along its velocity and acceleration between
    updates (input_pos_vel_accel), so a 10-50 Hz stream does not make a staircase, and shapes its desired
    state towards it (jerk-limited). At the timeout velocity and acceleration are zeroed, still shaped: a
    jerk-limited stop at the position target as the timeout left it (it is not reset to the message's)."""
    if submode is Submode.POSVELACCEL:
        if dt_s > timeout_s:
            frozen = t.position_m + t.velocity_mps * timeout_s + 0.5 * t.acceleration_mps2 * timeout_s * timeout_s
            return GuidedTarget(TargetKind.POSITION, position_m=frozen, yaw_rad=t.yaw_rad, shaped=True)
        dt = max(dt_s, 0.0)
        return GuidedTarget(TargetKind.POSITION, position_m=t.position_m + t.velocity_mps * dt
                            + 0.5 * t.acceleration_mps2 * dt * dt, velocity_mps=t.velocity_mps
                            + t.acceleration_mps2 * dt, acceleration_mps2=t.acceleration_mps2, yaw_rad=t.yaw_rad,
                            max_climb_mps=t.max_climb_mps, max_descent_mps=t.max_descent_mps, shaped=True)
    if submode is Submode.ANGLE and dt_s > timeout_s:
        return GuidedTarget(TargetKind.ATTITUDE, attitude_rad=np.array([0.0, 0.0, t.attitude_rad[2]]))
    return None

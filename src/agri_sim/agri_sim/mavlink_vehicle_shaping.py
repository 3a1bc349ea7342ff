"""Horizontal kinematic input shaping of the simulated ArduCopter's GUIDED position controller (pure).

ArduCopter does not hand a SET_POSITION_TARGET_LOCAL_NED (position + velocity + acceleration)
straight to its PID cascade: ``AC_PosControl::input_pos_vel_accel_NE_cm`` first moves an internal
*desired* kinematic state (position, velocity, acceleration) towards the target along a
jerk-limited path, and the position/velocity PIDs then correct the vehicle around that desired
state, with the desired velocity and acceleration fed forward. Behaviour modelled here (a
re-implementation from ArduPilot's documented algorithm in ``AP_Math/control.cpp``, SI units):

- each step, the desired state first coasts: p += v dt + a dt^2 / 2, v += a dt;
- the position error to the target gives a velocity correction by the square-root controller
  (linear gain ``k_v = jerk_max / accel_max`` near the target, sqrt(2 a d) far from it), biased by
  the closing rate, limited to ``vel_max`` (WPNAV_SPEED): the target's velocity is added on top
  unlimited (``limit_output = false`` in GUIDED);
- the velocity error gives an acceleration demand ``k_v (v_target - v)``, limited to
  ``accel_max`` (WPNAV_ACCEL) with braking along the track taking priority over cross-track, and
  the target's acceleration is added on top unlimited;
- the desired acceleration moves towards that demand at most ``jerk_max`` (PSC_JERK_XY) per second.

So a trapezoidal reference whose acceleration jumps is followed along a path the airframe can
fly (the acceleration ramps at the jerk limit), and the PIDs see only what the model misses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agri_common.types import FloatArray


def sqrt_controller(error: float, p: float, second_ord_lim: float, dt_s: float) -> float:
    """Linear ``p * error`` near zero, ``sqrt(2 lim (|e| - lim / 2p^2))`` beyond; never overshoots in ``dt_s``."""
    if second_ord_lim <= 0.0:
        rate = error * p
    elif p <= 0.0:
        rate = math.copysign(math.sqrt(2.0 * second_ord_lim * abs(error)), error)
    else:
        linear = second_ord_lim / (p * p)
        if abs(error) > linear:
            rate = math.copysign(math.sqrt(2.0 * second_ord_lim * (abs(error) - linear / 2.0)), error)
        else:
            rate = error * p
    if dt_s > 0.0:
        bound = abs(error) / dt_s
        rate = min(max(rate, -bound), bound)
    return rate


def sqrt_controller_rate(error: float, rate_cmd: float, closing: float, p: float, second_ord_lim: float) -> float:
    """Rate of change of :func:`sqrt_controller`'s output while the error closes at ``closing``."""
    if rate_cmd * closing <= 0.0:
        return 0.0
    if second_ord_lim <= 0.0:
        return -p * closing
    if p > 0.0 and abs(error) <= second_ord_lim / (p * p):
        return -p * closing
    return 0.0 if rate_cmd == 0.0 else -(second_ord_lim / abs(rate_cmd)) * closing


def _limit_length(v: FloatArray, limit: float) -> FloatArray:
    n = float(math.hypot(v[0], v[1]))
    return v * (max(limit, 0.0) / n) if n > max(limit, 0.0) else v


def limit_accel_braking_first(vel: FloatArray, accel: FloatArray, accel_max: float) -> FloatArray:
    """Limit a 2-D acceleration to ``accel_max``: braking along ``vel`` first, else cross-track first."""
    speed = float(math.hypot(vel[0], vel[1]))
    if speed <= 0.0:
        return _limit_length(accel, accel_max)
    accel = _limit_length(accel, 2.0 * accel_max)
    u = vel / speed
    along = float(accel @ u)
    cross = accel - u * along
    if along > 0.0:
        cross = _limit_length(cross, accel_max)
        room = math.sqrt(max(accel_max ** 2 - float(cross @ cross), 0.0))
        return np.asarray(cross + u * min(along, room), dtype=np.float64)
    along = max(along, -accel_max)
    cross = _limit_length(cross, math.sqrt(max(accel_max ** 2 - along * along, 0.0)))
    return np.asarray(cross + u * along, dtype=np.float64)


@dataclass
class HorizontalShaper:
    """The desired horizontal kinematic state (ENU x, y) that follows a GUIDED target."""

    vel_max_mps: float = 5.0
    accel_max_mps2: float = 2.5
    jerk_max_mps3: float = 5.0
    pos_m: FloatArray | None = None
    vel_mps: FloatArray | None = None
    acc_mps2: FloatArray | None = None

    def reset(self, pos_m: FloatArray, vel_mps: FloatArray) -> None:
        """Start from the vehicle's position and velocity, with no acceleration."""
        self.pos_m = np.array(pos_m[0:2], dtype=np.float64)
        self.vel_mps = np.array(vel_mps[0:2], dtype=np.float64)
        self.acc_mps2 = np.zeros(2)

    @property
    def active(self) -> bool:
        """Initialised (since the last reset)."""
        return self.pos_m is not None

    def step(self, target_pos_m: FloatArray, target_vel_mps: FloatArray, target_acc_mps2: FloatArray,
             dt_s: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Advance one step towards the target; returns the desired (position, velocity, acceleration)."""
        p, v, a = self.pos_m, self.vel_mps, self.acc_mps2
        if p is None or v is None or a is None:
            raise RuntimeError("HorizontalShaper.step() before reset()")
        p = p + v * dt_s + 0.5 * a * dt_s * dt_s
        v = v + a * dt_s
        tp, tv, ta = (np.asarray(x[0:2], dtype=np.float64) for x in (target_pos_m, target_vel_mps, target_acc_mps2))
        k_v = self.jerk_max_mps3 / self.accel_max_mps2
        err = tp - p
        dist = float(math.hypot(err[0], err[1]))
        corr = np.zeros(2)
        if dist > 0.0:
            closing = float((v - tv) @ err) / dist
            c = sqrt_controller(dist, k_v, self.accel_max_mps2, dt_s)
            c += sqrt_controller_rate(dist, c, closing, k_v, self.accel_max_mps2) / k_v
            c = min(max(c, -self.vel_max_mps), self.vel_max_mps)
            corr = err * (c / dist)
        demand = limit_accel_braking_first(v, (tv + corr - v) * k_v, self.accel_max_mps2) + ta
        a = a + _limit_length(demand - a, self.jerk_max_mps3 * dt_s)
        self.pos_m, self.vel_mps, self.acc_mps2 = p, v, a
        return p.copy(), v.copy(), a.copy()

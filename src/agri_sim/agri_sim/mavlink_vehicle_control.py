"""Inner loops of the simulated autopilot: guided targets -> thrust and body torque.

A cascade in the spirit of ArduCopter's position and attitude controllers, kept
simple (ENU/FLU, SI, one drone, scalar maths):

- position: velocity demand = feed-forward + sqrt-shaped P on the error
  (ArduPilot's ``sqrt_controller``), limited to the horizontal speed limit;
- velocity: acceleration demand = feed-forward + P + I on the velocity error,
  limited to the acceleration limit;
- acceleration -> desired thrust vector m (a + g z) with tilt <= ANGLE_MAX,
  collective thrust its projection on the body z axis, desired roll/pitch from
  its direction and the yaw set-point;
- attitude: angle P (6 /s; ATC_ANG_*_P is 4.5, ours is a little higher to match the recorded
  pitch response) plus the rate of the demand (feed-forward, as
  ArduPilot's input shaping) -> body-rate demand; rate loop
  moment = J K_rate (rate demand - rate), clipped by the vehicle's limits.

``update(t_s, state, target) -> ControlCommand`` like every controller here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from agri_common.types import GRAVITY_MPS2, ControlCommand, DroneStateCore, FloatArray
from agri_common.vehicle import VehicleParams
from agri_sim.dynamics import body_z_world


class TargetKind(Enum):
    """What the autopilot asks the inner loops to track."""

    IDLE = "idle"  # motors stopped (disarmed, or armed on the ground)
    POSITION = "position"  # position (+ optional velocity/acceleration feed-forward)
    VELOCITY = "velocity"  # velocity (+ acceleration feed-forward), position free
    ATTITUDE = "attitude"  # roll/pitch/yaw + climb rate or thrust


@dataclass(frozen=True)
class GuidedTarget:
    """An inner-loop target (ENU, SI). ``thrust_norm`` < 0 means "climb_rate_mps is the demand"."""

    kind: TargetKind
    position_m: FloatArray = field(default_factory=lambda: np.zeros(3))
    velocity_mps: FloatArray = field(default_factory=lambda: np.zeros(3))
    acceleration_mps2: FloatArray = field(default_factory=lambda: np.zeros(3))
    yaw_rad: float = math.nan  # NaN: keep the current heading
    attitude_rad: FloatArray = field(default_factory=lambda: np.zeros(3))
    climb_rate_mps: float = 0.0
    thrust_norm: float = -1.0
    max_climb_mps: float = 2.5
    max_descent_mps: float = 1.5


@dataclass(frozen=True)
class InnerLoopGains:
    """Cascade gains (per unit mass/inertia) and limits."""

    kp_pos_per_s: float = 1.0
    kp_vel_per_s: float = 2.0
    ki_vel_per_s2: float = 0.5
    kp_z_per_s: float = 1.0
    kp_vz_per_s: float = 4.0
    kp_angle_per_s: float = 6.0
    kp_rate_per_s: float = 18.0
    kp_yaw_per_s: float = 2.0
    kp_yaw_rate_per_s: float = 6.0
    max_speed_xy_mps: float = 5.0
    max_accel_xy_mps2: float = 2.5
    brake_fraction: float = 0.6
    max_accel_z_mps2: float = 2.5
    max_tilt_rad: float = math.radians(30.0)
    max_rate_radps: float = math.radians(90.0)
    rate_feedforward: bool = True


class CopterInnerLoops:
    """The position / velocity / attitude cascade of one simulated copter."""

    def __init__(self, vehicle: VehicleParams, gains: InnerLoopGains | None = None, hover_thrust: float = 0.5) -> None:
        self.vehicle = vehicle
        self.gains = gains if gains is not None else InnerLoopGains()
        self.hover_thrust = hover_thrust
        self._vel_integral = np.zeros(3)
        self._prev_att: FloatArray | None = None

    def reset(self) -> None:
        """Forget the velocity integrator and the previous attitude demand."""
        self._vel_integral = np.zeros(3)
        self._prev_att = None

    def _velocity_demand(self, state: DroneStateCore, target: GuidedTarget) -> FloatArray:
        g = self.gains
        if target.kind is TargetKind.VELOCITY:
            v = target.velocity_mps.copy()
        else:
            err = target.position_m - state.position_m
            exy = float(math.hypot(err[0], err[1]))
            # sqrt controller: linear near the target, sqrt(2 a d) far away (braking distance)
            decel = g.brake_fraction * g.max_accel_xy_mps2
            lin = decel / (g.kp_pos_per_s ** 2)
            if exy <= lin:
                sxy = g.kp_pos_per_s * exy
            else:
                sxy = math.sqrt(2.0 * decel * (exy - lin / 2.0))
            v = np.zeros(3)
            if exy > 1e-9:
                v[0:2] = err[0:2] / exy * sxy
            v[2] = g.kp_z_per_s * err[2]
            v = v + target.velocity_mps
        sxy = float(math.hypot(v[0], v[1]))
        if sxy > g.max_speed_xy_mps:
            v[0:2] *= g.max_speed_xy_mps / sxy
        v[2] = min(max(v[2], -target.max_descent_mps), target.max_climb_mps)
        return v

    def _accel_demand(self, dt_s: float, state: DroneStateCore, target: GuidedTarget, v_dem: FloatArray) -> FloatArray:
        g = self.gains
        err = v_dem - state.velocity_mps
        a = target.acceleration_mps2 + g.kp_vel_per_s * err + g.ki_vel_per_s2 * self._vel_integral
        a[2] = target.acceleration_mps2[2] + g.kp_vz_per_s * err[2] + g.ki_vel_per_s2 * self._vel_integral[2]
        axy = float(math.hypot(a[0], a[1]))
        if axy > g.max_accel_xy_mps2:
            a[0:2] *= g.max_accel_xy_mps2 / axy
        elif float(np.linalg.norm(err)) < 0.5:  # integrate only near the demand, unsaturated (anti-windup)
            self._vel_integral = np.clip(self._vel_integral + err * dt_s, -1.0, 1.0)
        a[2] = min(max(a[2], -g.max_accel_z_mps2), g.max_accel_z_mps2)
        return a

    def _attitude_from_accel(self, a: FloatArray, yaw_rad: float) -> tuple[FloatArray, float]:
        """Desired (roll, pitch, yaw) and the thrust magnitude per unit mass for acceleration ``a``."""
        f = a + np.array([0.0, 0.0, GRAVITY_MPS2])
        f[2] = max(f[2], 0.1 * GRAVITY_MPS2)
        tilt_max = self.gains.max_tilt_rad
        fxy = float(math.hypot(f[0], f[1]))
        if fxy > f[2] * math.tan(tilt_max):
            f[0:2] *= f[2] * math.tan(tilt_max) / fxy
        cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
        # rotate into the heading frame, then ZYX: pitch about y, roll about x
        fx_h = cy * f[0] + sy * f[1]
        fy_h = -sy * f[0] + cy * f[1]
        pitch = math.atan2(fx_h, f[2])
        roll = math.atan2(-fy_h, math.hypot(fx_h, f[2]))
        return np.array([roll, pitch, yaw_rad]), float(np.linalg.norm(f))

    def _moment(self, state: DroneStateCore, att_dem: FloatArray, dt_s: float) -> FloatArray:
        g = self.gains
        err = att_dem - state.attitude_rad
        err[2] = math.atan2(math.sin(err[2]), math.cos(err[2]))
        rate_dem = np.array([g.kp_angle_per_s * err[0], g.kp_angle_per_s * err[1], g.kp_yaw_per_s * err[2]])
        if self._prev_att is not None and g.rate_feedforward:  # demand-rate feed-forward (input shaping)
            d = att_dem - self._prev_att
            d[2] = math.atan2(math.sin(d[2]), math.cos(d[2]))
            rate_dem = rate_dem + d / dt_s
        self._prev_att = att_dem.copy()
        rate_dem = np.clip(rate_dem, -g.max_rate_radps, g.max_rate_radps)
        kr = np.array([g.kp_rate_per_s, g.kp_rate_per_s, g.kp_yaw_rate_per_s])
        J = self.vehicle.inertia_kgm2(state.tank_l)
        m = J * kr * (rate_dem - state.body_rate_radps)
        limit = np.asarray(self.vehicle.max_moment_nm, dtype=np.float64)
        return np.asarray(np.clip(m, -limit, limit), dtype=np.float64)

    def update(self, t_s: float, state: DroneStateCore, target: GuidedTarget, dt_s: float = 0.01) -> ControlCommand:
        """Thrust and torque for this step (``t_s`` unused: the loops are time-invariant)."""
        del t_s
        yaw = float(state.attitude_rad[2]) if math.isnan(target.yaw_rad) else target.yaw_rad
        zero = np.zeros(3)
        if target.kind is TargetKind.IDLE:
            self.reset()
            return ControlCommand(thrust_world_n=zero, collective_thrust_n=0.0, moment_body_nm=zero,
                                  attitude_setpoint_rad=state.attitude_rad)
        mass = state.mass_kg
        if target.kind is TargetKind.ATTITUDE:
            att = target.attitude_rad.copy()
            tilt = math.cos(state.attitude_rad[0]) * math.cos(state.attitude_rad[1])
            if target.thrust_norm >= 0.0:
                thrust = target.thrust_norm / self.hover_thrust * mass * GRAVITY_MPS2
            else:
                vz = min(max(target.climb_rate_mps, -target.max_descent_mps), target.max_climb_mps)
                az = self.gains.kp_vz_per_s * (vz - state.velocity_mps[2])
                az = min(max(az, -self.gains.max_accel_z_mps2), self.gains.max_accel_z_mps2)
                thrust = mass * (GRAVITY_MPS2 + az) / max(tilt, 0.3)
        else:
            v_dem = self._velocity_demand(state, target)
            a_dem = self._accel_demand(dt_s, state, target, v_dem)
            att, f_per_kg = self._attitude_from_accel(a_dem, yaw)
            b3 = _body_z(state.attitude_rad)
            f_vec = f_per_kg * _body_z(att)
            thrust = mass * max(float(f_vec @ b3), 0.0)
        thrust = min(max(thrust, self.vehicle.min_thrust_n), self.vehicle.max_thrust_n)
        return ControlCommand(thrust_world_n=thrust * _body_z(state.attitude_rad), collective_thrust_n=thrust,
                              moment_body_nm=self._moment(state, att, dt_s), attitude_setpoint_rad=att)



def _body_z(att: FloatArray) -> FloatArray:
    """Body +z axis in the world frame for one (roll, pitch, yaw) (the plant's own formula)."""
    return np.asarray(body_z_world(np.asarray(att, dtype=np.float64).reshape(1, 3))[0], dtype=np.float64)

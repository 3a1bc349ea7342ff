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
from dataclasses import dataclass, field, replace
from enum import Enum

import numpy as np

from agri_common.types import GRAVITY_MPS2, ControlCommand, DroneStateCore, FloatArray
from agri_common.vehicle import VehicleParams
from agri_sim.dynamics import body_z_world
from agri_sim.mavlink_vehicle_config import CopterParams
from agri_sim.mavlink_vehicle_shaping import HorizontalShaper

INTEGRATE_BELOW_MPS = 0.5
"""The velocity integrator runs only while the (filtered) velocity error is below this (m/s)."""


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
    shaped: bool = False
    """Horizontal position/velocity/acceleration go through the kinematic input shaping first (GUIDED
    PosVelAccel, :mod:`agri_sim.mavlink_vehicle_shaping`); otherwise they reach the cascade as given."""


@dataclass(frozen=True)
class InnerLoopGains:
    """Cascade gains (per unit mass/inertia) and limits; defaults are ArduCopter's (see ``from_params``).

    Position and velocity gains are the PSC_* defaults of ArduCopter 4.6 (AC_PosControl.cpp,
    Copter): PSC_POSXY_P 1.0, PSC_VELXY_P 2.0 / I 1.0 / D 0.5 / IMAX 1000 cm/s^2, PSC_VELXY_FLTE and
    _FLTD 5 Hz, PSC_POSZ_P 1.0, PSC_VELZ_P 5.0. WPNAV_SPEED and WPNAV_ACCEL limit the corrections
    (ArduPilot's ``set_correction_speed_accel_NE_cm`` and ``limit_output=false`` in GUIDED): a velocity or
    acceleration feed-forward is added on top unlimited, and only the total acceleration is limited, by
    the lean angle.
    """

    kp_pos_per_s: float = 1.0
    kp_vel_per_s: float = 2.0
    ki_vel_per_s2: float = 1.0
    kd_vel_s: float = 0.5
    i_max_mps2: float = 10.0
    vel_error_filter_hz: float = 5.0
    vel_d_filter_hz: float = 5.0
    kp_z_per_s: float = 1.0
    kp_vz_per_s: float = 5.0
    ki_vz_per_s2: float = 0.5
    kp_angle_per_s: float = 6.0
    kp_rate_per_s: float = 18.0
    kp_yaw_per_s: float = 2.0
    kp_yaw_rate_per_s: float = 6.0
    max_speed_xy_mps: float = 5.0
    max_accel_xy_mps2: float = 2.5
    jerk_xy_mps3: float = 5.0
    brake_fraction: float = 0.6
    max_accel_z_mps2: float = 2.5
    max_tilt_rad: float = math.radians(30.0)
    max_rate_radps: float = math.inf
    max_ang_accel_radps2: tuple[float, float, float] = (math.radians(1100.0), math.radians(1100.0),
                                                        math.radians(270.0))
    rate_feedforward: bool = True


    @classmethod
    def from_params(cls, p: CopterParams) -> InnerLoopGains:
        """Gains and limits from ArduCopter parameters (cm, cm/s, cdeg converted to SI).

        The shaping jerk is PSC_JERK_XY capped, as AC_PosControl does with bf feed-forward on, at
        0.5 sqrt(WPNAV_ACCEL * g * min(ATC_ACCEL_R_MAX, ATC_ACCEL_P_MAX)) (the jerk the attitude
        controller's angular acceleration limit allows).
        """
        accel = p.WPNAV_ACCEL / 100.0
        ang_acc = tuple(math.radians(v / 100.0) for v in (p.ATC_ACCEL_R_MAX, p.ATC_ACCEL_P_MAX, p.ATC_ACCEL_Y_MAX))
        snap = min(ang_acc[0], ang_acc[1]) * GRAVITY_MPS2
        jerk = p.PSC_JERK_XY if snap <= 0.0 else min(p.PSC_JERK_XY, 0.5 * math.sqrt(accel * snap))
        return cls(kp_pos_per_s=p.PSC_POSXY_P, kp_vel_per_s=p.PSC_VELXY_P, ki_vel_per_s2=p.PSC_VELXY_I,
                   kd_vel_s=p.PSC_VELXY_D, i_max_mps2=p.PSC_VELXY_IMAX / 100.0, vel_error_filter_hz=p.PSC_VELXY_FLTE,
                   vel_d_filter_hz=p.PSC_VELXY_FLTD, kp_z_per_s=p.PSC_POSZ_P, kp_vz_per_s=p.PSC_VELZ_P,
                   max_speed_xy_mps=p.WPNAV_SPEED / 100.0, max_accel_xy_mps2=accel, jerk_xy_mps3=jerk,
                   max_tilt_rad=math.radians(p.ANGLE_MAX / 100.0),
                   max_ang_accel_radps2=(ang_acc[0], ang_acc[1], ang_acc[2]))


def _alpha(cutoff_hz: float, dt_s: float) -> float:
    """First-order low-pass coefficient (ArduPilot's ``calc_lowpass_alpha_dt``); 0 Hz: no filter."""
    if cutoff_hz <= 0.0:
        return 1.0
    rc = 1.0 / (2.0 * math.pi * cutoff_hz)
    return dt_s / (dt_s + rc)


class CopterInnerLoops:
    """The position / velocity / attitude cascade of one simulated copter."""

    def __init__(self, vehicle: VehicleParams, gains: InnerLoopGains | None = None, hover_thrust: float = 0.5) -> None:
        self.vehicle = vehicle
        self.gains = gains if gains is not None else InnerLoopGains()
        self.hover_thrust = hover_thrust
        self.reset()

    def set_gains(self, gains: InnerLoopGains) -> None:
        """New gains and limits (a PARAM_SET): the integrator and filters carry on."""
        self.gains = gains
        self._shaper.vel_max_mps = gains.max_speed_xy_mps
        self._shaper.accel_max_mps2 = gains.max_accel_xy_mps2
        self._shaper.jerk_max_mps3 = gains.jerk_xy_mps3

    def reset(self) -> None:
        """Forget the velocity integrator, the error filters and the previous attitude demand."""
        self._vel_integral = np.zeros(3)
        self._err_xy: FloatArray | None = None
        self._d_xy = np.zeros(2)
        self._prev_att: FloatArray | None = None
        self._shaped_vel: FloatArray | None = None
        self._shaped_accel = np.zeros(3)
        self._last_vel = np.zeros(3)
        self._dt_s = 0.01
        g = self.gains
        self._shaper = HorizontalShaper(g.max_speed_xy_mps, g.max_accel_xy_mps2, g.jerk_xy_mps3)

    def _velocity_demand(self, state: DroneStateCore, target: GuidedTarget) -> FloatArray:
        """Feed-forward velocity plus the position correction (the correction limited, the sum not)."""
        g = self.gains
        if target.kind is TargetKind.VELOCITY:
            return self._shaped_velocity(target)
        err = target.position_m - state.position_m
        exy = float(math.hypot(err[0], err[1]))
        # sqrt controller: linear near the target, sqrt(2 a d) far away (braking distance)
        decel = g.brake_fraction * g.max_accel_xy_mps2
        lin = decel / (g.kp_pos_per_s ** 2)
        if exy <= lin:
            sxy = g.kp_pos_per_s * exy
        else:
            sxy = math.sqrt(2.0 * decel * (exy - lin / 2.0))
        sxy = min(sxy, g.max_speed_xy_mps)
        corr = np.zeros(3)
        if exy > 1e-9:
            corr[0:2] = err[0:2] / exy * sxy
        corr[2] = min(max(g.kp_z_per_s * err[2], -target.max_descent_mps), target.max_climb_mps)
        return np.asarray(corr + target.velocity_mps, dtype=np.float64)

    def _shaped_velocity(self, target: GuidedTarget) -> FloatArray:
        """A velocity target reached at WPNAV_ACCEL (ArduPilot's ``input_vel_accel``, without the jerk limit).

        The ramp's acceleration is fed forward (``self._shaped_accel``), so the PID only sees small errors.
        """
        g = self.gains
        if self._shaped_vel is None:
            self._shaped_vel = self._last_vel.copy()
        dv = np.asarray(target.velocity_mps, dtype=np.float64) - self._shaped_vel
        step = g.max_accel_xy_mps2 * self._dt_s
        n = float(math.hypot(dv[0], dv[1]))
        if n > step:
            dv[0:2] *= step / n
        self._shaped_accel = np.zeros(3)
        self._shaped_accel[0:2] = dv[0:2] / self._dt_s
        self._shaped_vel = self._shaped_vel + np.array([dv[0], dv[1], 0.0])
        self._shaped_vel[2] = float(target.velocity_mps[2])
        return self._shaped_vel.copy()

    def _shape(self, state: DroneStateCore, target: GuidedTarget, dt_s: float) -> GuidedTarget:
        """The target with its horizontal part replaced by the shaped desired state."""
        if not self._shaper.active:
            self._shaper.reset(state.position_m, state.velocity_mps)
        p, v, a = self._shaper.step(target.position_m, target.velocity_mps, target.acceleration_mps2, dt_s)
        pos, vel, acc = (np.array(x, dtype=np.float64) for x in
                         (target.position_m, target.velocity_mps, target.acceleration_mps2))
        pos[0:2], vel[0:2], acc[0:2] = p, v, a
        return replace(target, position_m=pos, velocity_mps=vel, acceleration_mps2=acc)

    def _accel_demand(self, dt_s: float, state: DroneStateCore, target: GuidedTarget, v_dem: FloatArray) -> FloatArray:
        """Feed-forward acceleration plus the velocity PID (AC_PID_2D: filtered error, D on it, I to IMAX)."""
        g = self.gains
        err = v_dem - state.velocity_mps
        e_raw = err[0:2]
        if self._err_xy is None:
            self._err_xy = e_raw.copy()
            self._d_xy = np.zeros(2)
        prev = self._err_xy
        e_f = prev + (e_raw - prev) * _alpha(g.vel_error_filter_hz, dt_s)
        self._d_xy = self._d_xy + ((e_f - prev) / dt_s - self._d_xy) * _alpha(g.vel_d_filter_hz, dt_s)
        self._err_xy = e_f
        corr = np.zeros(3)
        corr[0:2] = g.kp_vel_per_s * e_f + self._vel_integral[0:2] + g.kd_vel_s * self._d_xy
        axy = float(math.hypot(corr[0], corr[1]))
        if axy > g.max_accel_xy_mps2:
            corr[0:2] *= g.max_accel_xy_mps2 / axy
        elif float(math.hypot(e_f[0], e_f[1])) < INTEGRATE_BELOW_MPS:
            # integrate only near the demand and unlimited (anti-windup), up to IMAX: ArduPilot's
            # kinematic input shaping keeps the PID errors this small; without it, a step would wind it up
            i_xy = self._vel_integral[0:2] + g.ki_vel_per_s2 * e_f * dt_s
            n = float(math.hypot(i_xy[0], i_xy[1]))
            self._vel_integral[0:2] = i_xy if n <= g.i_max_mps2 else i_xy * (g.i_max_mps2 / n)
        az = g.kp_vz_per_s * err[2] + self._vel_integral[2]
        if abs(az) < g.max_accel_z_mps2:
            self._vel_integral[2] = min(max(self._vel_integral[2] + g.ki_vz_per_s2 * err[2] * dt_s,
                                            -g.i_max_mps2), g.i_max_mps2)
        corr[2] = min(max(az, -g.max_accel_z_mps2), g.max_accel_z_mps2)
        ff = target.acceleration_mps2 if target.kind is not TargetKind.VELOCITY else self._shaped_accel
        return np.asarray(corr + ff, dtype=np.float64)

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
        ang_acc = np.clip(kr * (rate_dem - state.body_rate_radps), -np.asarray(g.max_ang_accel_radps2),
                          np.asarray(g.max_ang_accel_radps2))
        m = J * ang_acc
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
            self._last_vel, self._dt_s = state.velocity_mps, dt_s
            if target.kind is not TargetKind.VELOCITY:
                self._shaped_vel = None  # a later velocity leg starts from the velocity it finds
            if target.kind is TargetKind.POSITION and target.shaped:
                target = self._shape(state, target, dt_s)
            else:
                self._shaper.pos_m = None  # the next shaped leg starts from where the vehicle is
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

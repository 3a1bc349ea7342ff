"""The fleet stepper: n drones, one control period per :meth:`FleetSim.step`.

Step semantics (the lockstep contract of ARCHITECTURE.md): the sim is at control
step ``k`` (``step_index``) at time ``t_s = k / control_rate_hz``; ``states()`` is
state ``k``; ``step(commands_k)`` holds command ``k`` over
[t_k, t_k+1) (zero-order hold), integrates RK4 at ``integration_rate_hz`` and
leaves the sim at state ``k + 1``.

Commands are :class:`agri_common.types.ControlCommand`: the applied inputs are
``collective_thrust_n`` along body +z and ``moment_body_nm`` (the torque J Gamma),
saturated by the VehicleParams limits, and ``spray`` (valve). The other fields
(``thrust_world_n``, ``attitude_setpoint_rad``) are not used by the plant.

Hold: a drone holds during a step when its command is ``None`` (none arrived),
has ``hold=True``, or the caller's ``hold`` mask says so (timeouts, lost
controllers). A holding drone is flown by an internal cascaded PD hover law
(:func:`agri_sim.kernels.hover_track`, gains :class:`HoverGains`) toward the
position and yaw it had when the hold began, with the spray off; a drone that
was landed when its hold began stays on the ground with zero thrust. When
commands resume the hold ends and the target is forgotten (a new hold captures
a new target). ``holding`` is reported in the state.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from agri_common.types import BoolArray, ControlCommand, DroneStateCore, FloatArray
from agri_common.vehicle import VehicleParams
from agri_sim import kernels
from agri_sim.disturbance import DisturbanceConfig, DisturbanceProcess
from agri_sim.dynamics import (
    C_MOMENT,
    C_SPRAY,
    C_THRUST,
    NC,
    NX,
    X_ATT,
    X_MOMENT,
    X_POS,
    X_TANK,
    X_THRUST,
    PlantParams,
    mass_and_inertia,
)
from agri_sim.errors import SimCommandError, SimConfigError


@dataclass(frozen=True)
class HoverGains:
    """Gains of the internal hover-and-track law (holds, benchmarks); SI, per unit mass/inertia.

    Position loop about 1.1 rad/s (damping ~0.9), altitude 1.4 rad/s, attitude
    8 rad/s: slow and safe for a 40 kg sprayer, well inside the 100 Hz loop.
    """

    kp_xy_per_s2: float = 1.2
    kd_xy_per_s: float = 2.0
    kp_z_per_s2: float = 2.0
    kd_z_per_s: float = 2.6
    kp_att_per_s2: float = 64.0
    kd_att_per_s: float = 13.0
    kp_yaw_per_s2: float = 9.0
    kd_yaw_per_s: float = 6.0
    max_tilt_rad: float = math.radians(20.0)
    max_climb_acc_mps2: float = 3.0

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            if not (math.isfinite(value) and value >= 0.0):
                raise SimConfigError(f"hover gain {name}={value!r} must be finite and >= 0")
        if not 0.0 < self.max_tilt_rad < math.pi / 2:
            raise SimConfigError(f"hover gain max_tilt_rad={self.max_tilt_rad!r} must be in (0, pi/2)")

    def vector(self) -> FloatArray:
        """(10,) packed gains in the order :func:`agri_sim.kernels.hover_track` reads."""
        return np.array([self.kp_xy_per_s2, self.kd_xy_per_s, self.kp_z_per_s2, self.kd_z_per_s,
                         self.kp_att_per_s2, self.kd_att_per_s, self.kp_yaw_per_s2, self.kd_yaw_per_s,
                         self.max_tilt_rad, self.max_climb_acc_mps2])


@dataclass(frozen=True)
class SimConfig:
    """Rates and ground rule of the stepper."""

    control_rate_hz: float = 100.0
    integration_rate_hz: float = 1000.0
    touchdown_speed_mps: float = 1.0
    hold_gains: HoverGains = field(default_factory=HoverGains)

    def __post_init__(self) -> None:
        for name in ("control_rate_hz", "integration_rate_hz", "touchdown_speed_mps"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise SimConfigError(f"sim parameter {name}={value!r} must be finite and > 0 (dt <= 0)")
        ratio = self.integration_rate_hz / self.control_rate_hz
        if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-9:
            raise SimConfigError(
                f"integration_rate_hz={self.integration_rate_hz} must be an integer multiple of "
                f"control_rate_hz={self.control_rate_hz}"
            )

    @property
    def substeps(self) -> int:
        """RK4 substeps per control period."""
        return round(self.integration_rate_hz / self.control_rate_hz)

    @property
    def control_dt_s(self) -> float:
        """Control period (s)."""
        return 1.0 / self.control_rate_hz

    @property
    def integration_dt_s(self) -> float:
        """RK4 step (s), control period / substeps exactly."""
        return self.control_dt_s / self.substeps


class FleetSim:
    """n drones of one VehicleParams under one DisturbanceConfig (see module doc).

    Args:
        vehicle: the airframe (all drones alike).
        disturbance: wind, gusts, drag and random disturbances.
        n_drones: fleet size (>= 1).
        initial_positions_m: (n, 3) ENU start positions; z = 0 starts landed, z < 0 is refused.
        seed: overrides ``disturbance.seed`` when given.
        config: rates, touchdown speed, hold gains.
        initial_yaw_rad: (n,) start headings (default 0).
    """

    def __init__(
        self, vehicle: VehicleParams, disturbance: DisturbanceConfig, n_drones: int,
        initial_positions_m: npt.ArrayLike, *, seed: int | None = None, config: SimConfig | None = None,
        initial_yaw_rad: npt.ArrayLike | None = None,
    ) -> None:
        if isinstance(n_drones, bool) or not isinstance(n_drones, int) or n_drones < 1:
            raise SimConfigError(f"n_drones={n_drones!r} must be an integer >= 1")
        pos = np.asarray(initial_positions_m, dtype=np.float64)
        if pos.shape != (n_drones, 3) or not np.all(np.isfinite(pos)):
            raise SimConfigError(f"initial_positions_m must be {n_drones} finite (x, y, z) rows, got shape {pos.shape}")
        if np.any(pos[:, 2] < 0.0):
            raise SimConfigError("initial_positions_m: a drone starts below the ground (z < 0)")
        yaw = np.zeros(n_drones) if initial_yaw_rad is None else np.asarray(initial_yaw_rad, dtype=np.float64)
        if yaw.shape != (n_drones,) or not np.all(np.isfinite(yaw)):
            raise SimConfigError(f"initial_yaw_rad must be {n_drones} finite values, got shape {yaw.shape}")
        if seed is not None:
            disturbance = DisturbanceConfig(**{**disturbance.__dict__, "seed": seed})
        self.vehicle = vehicle
        self.disturbance = disturbance
        self.config = config if config is not None else SimConfig()
        self.params = PlantParams.from_vehicle(vehicle, disturbance.drag_enabled, self.config.touchdown_speed_mps)
        self._P = np.ascontiguousarray(self.params.vector)
        self._gains = self.config.hold_gains.vector()
        self._n = n_drones
        self._dist = DisturbanceProcess(disturbance, n_drones, self.config.substeps, self.config.integration_dt_s)
        self._x = np.zeros((n_drones, NX))
        self._x[:, X_POS] = pos
        self._x[:, 8] = (yaw + math.pi) % (2.0 * math.pi) - math.pi
        self._x[:, X_TANK] = vehicle.initial_tank_l
        self._landed = pos[:, 2] <= 0.0
        self._x[:, X_THRUST] = np.where(self._landed, 0.0, vehicle.hover_thrust_n(vehicle.initial_tank_l))
        self._cmd = np.zeros((n_drones, NC))
        self._applied = np.zeros((n_drones, NC))
        self._next_applied = np.zeros((n_drones, NC))
        self._rate_hz = self.config.control_rate_hz
        self._dt_s = self.config.integration_dt_s
        self._substeps = self.config.substeps
        self._holding = np.zeros(n_drones, dtype=np.bool_)
        self._hold_ref = np.zeros((n_drones, 7))
        self._hold_cmd = np.zeros((n_drones, NC))
        self._hold_att = np.zeros((n_drones, 3))
        self._contact = np.zeros(n_drones)
        self._work = kernels.new_work()
        self._k = 0
        self._warm_up()

    def _warm_up(self) -> None:
        """Compile or load the numba kernels now, on scratch copies (no state change)."""
        x, landed, contact = self._x.copy(), self._landed.copy(), self._contact.copy()
        kernels.advance(x, landed, self._cmd, self._dist.gust, self._dist.steady,
                        np.zeros((self._substeps, 3, self._n)), np.zeros((self._n, 6)), 0.0,
                        self.config.integration_dt_s, 0, self._P, contact, self._work)
        self._dist.warm_up(x)
        kernels.hover_track(x, landed, self._hold_ref, self._gains, self._P, self._hold_cmd.copy(), self._hold_att)

    # ----------------------------------------------------------------- stepping
    @property
    def n(self) -> int:
        """Number of drones."""
        return self._n

    @property
    def step_index(self) -> int:
        """Control step k of the current state."""
        return self._k

    @property
    def t_s(self) -> float:
        """Sim time of the current state, k / control_rate_hz (s)."""
        return self._k / self.config.control_rate_hz

    def step(self, commands: Sequence[ControlCommand | None], hold: Sequence[bool] | None = None) -> None:
        """Apply command k of every drone (``None``: hold) for one control period."""
        if len(commands) != self._n:
            raise SimCommandError(f"expected {self._n} commands, got {len(commands)}")
        cmd = self._cmd
        mask = np.zeros(self._n, dtype=np.bool_) if hold is None else np.array(hold, dtype=np.bool_)
        if mask.shape != (self._n,):
            raise SimCommandError(f"hold mask must have {self._n} entries, got shape {mask.shape}")
        for i, c in enumerate(commands):
            if c is None or c.hold:
                mask[i] = True
                continue
            cmd[i, C_THRUST] = c.collective_thrust_n
            cmd[i, C_MOMENT] = c.moment_body_nm
            cmd[i, C_SPRAY] = 1.0 if c.spray else 0.0
        self.step_array(cmd, mask)

    def step_array(self, cmd: FloatArray, hold: BoolArray) -> None:
        """Fast path: (n, 5) commands [thrust_n, moment_nm x3, valve] and an (n,) hold mask.

        Rows of holding drones are ignored (they may hold anything, even NaN). One
        kernel call integrates every drone over the whole control period; the
        buffers are preallocated, so a step allocates (almost) nothing.
        """
        n = self._n
        if cmd.shape != (n, NC) or hold.shape != (n,):
            raise SimCommandError(f"step_array wants ({n}, {NC}) commands and ({n},) hold")
        applied = self._next_applied
        np.copyto(applied, cmd)
        if np.count_nonzero(hold):
            started = hold & ~self._holding
            if started.any():
                self._hold_ref[started, 0:3] = self._x[started, 0:3]
                self._hold_ref[started, 3:6] = 0.0
                self._hold_ref[started, 6] = self._x[started, 8]
            kernels.hover_track(self._x, self._landed, self._hold_ref, self._gains, self._P, self._hold_cmd,
                                self._hold_att)
            applied[hold] = self._hold_cmd[hold]
        k = self._k
        t0 = k / self._rate_hz
        dist = self._dist
        dist.advance_to(t0)
        status = kernels.advance(self._x, self._landed, applied, dist.gust, dist.steady, dist.turbulence(k, self._x),
                                 dist.noise(k), t0, self._dt_s, self._substeps, self._P, self._contact, self._work)
        if status != 0:
            bad = np.flatnonzero(~np.isfinite(applied).all(axis=1)).tolist()
            raise SimCommandError(f"non-finite command for drone(s) {bad}; the step was not taken")
        self._next_applied, self._applied = self._applied, applied
        np.copyto(self._holding, hold)
        self._k = k + 1

    # ------------------------------------------------------------------ queries
    def state_array(self, copy: bool = True) -> FloatArray:
        """The (n, 17) state (layout in :mod:`agri_sim.dynamics`).

        ``copy=False`` returns the live array (fast path): read it, never write
        it, and do not keep it across a step.
        """
        return self._x.copy() if copy else self._x

    @property
    def landed(self) -> BoolArray:
        """(n,) on the ground (copy)."""
        return self._landed.copy()

    @property
    def holding(self) -> BoolArray:
        """(n,) held during the last step (copy)."""
        return self._holding.copy()

    def mass_kg(self) -> FloatArray:
        """(n,) current total mass (kg)."""
        return mass_and_inertia(self._x[:, X_TANK], self.params)[0]

    def tank_l(self) -> FloatArray:
        """(n,) liquid left (L)."""
        return self._x[:, X_TANK].copy()

    def spraying(self) -> BoolArray:
        """(n,) valve open during the last step with liquid left."""
        return (self._applied[:, C_SPRAY] > 0.5) & (self._x[:, X_TANK] > 0.0) & ~self._holding

    def applied_thrust_n(self) -> FloatArray:
        """(n,) thrust state (equals the saturated command without motor lag) (N)."""
        return self._x[:, X_THRUST].copy()

    def applied_moment_nm(self) -> FloatArray:
        """(n, 3) torque state (N m)."""
        return self._x[:, X_MOMENT].copy()

    def contact_speed_mps(self) -> FloatArray:
        """(n,) largest ground-contact speed that was too fast to count as a landing (m/s)."""
        return self._contact.copy()

    def wind_mps(self) -> FloatArray:
        """(n, 3) wind at the current time (m/s, ENU; with Dryden, each drone's turbulence at its airspeed)."""
        return self._dist.wind(self.t_s, self._x)

    def states(self) -> list[DroneStateCore]:
        """State k of every drone as core value types (arrays are views of one fresh copy)."""
        x = self._x[:, 0:13].copy()
        mass = self.mass_kg().tolist()
        tank = x[:, X_TANK].tolist()
        spraying = self.spraying().tolist()
        landed = self._landed.tolist()
        holding = self._holding.tolist()
        return [
            DroneStateCore(
                position_m=x[i, 0:3], velocity_mps=x[i, 3:6], attitude_rad=x[i, X_ATT], body_rate_radps=x[i, 9:12],
                mass_kg=mass[i], tank_l=tank[i], spraying=spraying[i], landed=landed[i], holding=holding[i],
            )
            for i in range(self._n)
        ]

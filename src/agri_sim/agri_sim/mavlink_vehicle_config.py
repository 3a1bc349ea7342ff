"""Configuration of the MAVLink vehicle endpoint (an ArduCopter look-alike over the sim core).

Defaults follow ArduCopter 4.6 (the reference SITL session of
``shared/reference/arducopter-guided.md``) where it shows them:

- position controller: the PSC_* defaults of ArduCopter 4.6 (AC_PosControl.cpp, Copter build),
  PSC_JERK_XY 5 m/s^3, ATC_ACCEL_R/P_MAX 110000 and ATC_ACCEL_Y_MAX 27000 cdeg/s^2 (ATC_RATE_*_MAX 0:
  no rate limit); :data:`SPRAYER_TUNE` is the tuning this project flies the formation's references with;
- boot timeline (s after the endpoint starts): first HEARTBEAT 0.86, "ArduPilot
  Ready" 2.30, EKF origin (home) 19.87, EKF using GPS 41.27; arming is refused
  with the STATUSTEXT lines of the recording until the EKF has a position;
- GUID_TIMEOUT 3 s; GUID_OPTIONS 0 (SET_ATTITUDE_TARGET thrust is a climb rate);
- takeoff at 1 m/s after a 1 s spool-up, land at LAND_SPEED 0.5 m/s, horizontal
  speed 5 m/s (WPNAV_SPEED 500) and acceleration 2.5 m/s^2 (WPNAV_ACCEL 250),
  ANGLE_MAX 30 deg, RTL_ALT 15 m, auto-disarm 2 s after touchdown (LAND) and
  DISARM_DELAY 10 s idle on the ground.

``speedup`` runs vehicle time faster than the wall clock, as SITL's --speedup.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from agri_sim.errors import SimConfigError

COPTER_PARAM_COUNT = 1354
"""PARAM_VALUE param_count the reference ArduCopter reports (we hold only a few)."""


@dataclass(frozen=True)
class BootTimeline:
    """When the simulated autopilot reaches each boot stage (vehicle s since start)."""

    first_heartbeat_s: float = 0.86
    ready_s: float = 2.30
    attitude_s: float = 5.0
    home_s: float = 19.87
    position_s: float = 41.27
    accels_consistent_s: float = 13.0
    gyros_consistent_s: float = 23.0

    def __post_init__(self) -> None:
        order = (self.first_heartbeat_s, self.ready_s, self.home_s, self.position_s)
        if not all(math.isfinite(t) and t >= 0.0 for t in order) or list(order) != sorted(order):
            raise SimConfigError(f"boot timeline must be finite and increasing, got {order}")

    @classmethod
    def quick(cls) -> BootTimeline:
        """A compressed boot for fleets and tests: ready at 0.5 s, position at 2 s."""
        return cls(first_heartbeat_s=0.1, ready_s=0.5, attitude_s=0.5, home_s=1.0, position_s=2.0,
                   accels_consistent_s=0.0, gyros_consistent_s=0.0)


@dataclass(frozen=True)
class CopterParams:
    """The ArduCopter parameters the endpoint honours (ArduPilot units: cm, cm/s, s)."""

    GUID_TIMEOUT: float = 3.0
    GUID_OPTIONS: float = 0.0
    MOT_THST_HOVER: float = 0.5
    LAND_SPEED: float = 50.0
    PILOT_SPEED_UP: float = 250.0
    PILOT_SPEED_DN: float = 150.0
    WPNAV_SPEED: float = 500.0
    WPNAV_ACCEL: float = 250.0
    WPNAV_SPEED_UP: float = 100.0
    ANGLE_MAX: float = 3000.0
    RTL_ALT: float = 1500.0
    DISARM_DELAY: float = 10.0
    PSC_POSXY_P: float = 1.0
    PSC_VELXY_P: float = 2.0
    PSC_VELXY_I: float = 1.0
    PSC_VELXY_D: float = 0.5
    PSC_VELXY_IMAX: float = 1000.0
    PSC_VELXY_FLTE: float = 5.0
    PSC_VELXY_FLTD: float = 5.0
    PSC_JERK_XY: float = 5.0
    PSC_POSZ_P: float = 1.0
    PSC_VELZ_P: float = 5.0
    ATC_ACCEL_R_MAX: float = 110000.0
    ATC_ACCEL_P_MAX: float = 110000.0
    ATC_ACCEL_Y_MAX: float = 27000.0

    def __post_init__(self) -> None:
        for name, value in self.__dict__.items():
            if not (math.isfinite(value) and value >= 0.0):
                raise SimConfigError(f"copter parameter {name}={value!r} must be finite and >= 0")
        if not 0.05 <= self.MOT_THST_HOVER <= 0.95:
            raise SimConfigError(f"MOT_THST_HOVER={self.MOT_THST_HOVER} must be in [0.05, 0.95]")

    def names(self) -> tuple[str, ...]:
        """Parameter names in index order."""
        return tuple(self.__dict__)

    @property
    def thrust_as_thrust(self) -> bool:
        """GUID_OPTIONS bit 3: SET_ATTITUDE_TARGET thrust is thrust, not a climb rate."""
        return bool(int(self.GUID_OPTIONS) & 8)


SPRAYER_TUNE: dict[str, float] = {
    "WPNAV_SPEED": 700.0, "WPNAV_ACCEL": 400.0,
    "PSC_POSXY_P": 2.0, "PSC_VELXY_P": 6.0, "PSC_JERK_XY": 20.0,
    "ATC_ACCEL_R_MAX": 180000.0, "ATC_ACCEL_P_MAX": 180000.0,
    "GUID_TIMEOUT": 0.5,
}
"""An integrator's tuning for the formation's references (detours up to 7 m/s and 4 m/s^2), every value
inside ArduPilot's documented range (PSC_POSXY_P 0.5-2, PSC_VELXY_P 0.1-6, PSC_JERK_XY 1-20,
ATC_ACCEL_R/P_MAX 0-180000 cdeg/s^2): WPNAV_SPEED/ACCEL at the formation's limits, so that the position
corrections may use them; the position and velocity P gains at the top of their ranges; the roll/pitch
angular acceleration at 1800 deg/s^2 (31 rad/s^2, within the simulated airframe's 52 rad/s^2), which
lets the shaping jerk rise from 5 to 17.5 m/s^3. Measured on the mission test's window (transit, two
passes, both detours): ArduCopter defaults 1.3 m max error, this tuning without the ATC change 0.16 m,
this tuning 0.10 m (direct SMC 0.07 m). With the default jerk of 5 m/s^3 the shaping alone cuts 0.2 m
off every 2 m/s^2 corner of the formation's trapezoidal speed profiles.
GUID_TIMEOUT 0.5 s (ArduPilot's range 0.1-5, default 3): a drone whose link drops moves its target on
along the last velocity only this long before it stops at the last position target; with the default
it ran on 3 s (12 m at the cruise) while the held fleet stopped."""


def parse_parm_file(path: str) -> dict[str, float]:
    """An ArduPilot parameter file (``NAME VALUE`` or ``NAME,VALUE`` per line, ``#`` comments)."""
    out: dict[str, float] = {}
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise SimConfigError(f"{path}: cannot read the parameter file: {exc}") from exc
    known = set(CopterParams().names())
    for n, raw in enumerate(lines, 1):
        line = raw.split("#", 1)[0].replace(",", " ").strip()
        if not line:
            continue
        parts = line.split()
        if len(parts) != 2:
            raise SimConfigError(f"{path}:{n}: expected 'NAME VALUE', got {raw.strip()!r}")
        if parts[0] not in known:
            raise SimConfigError(f"{path}:{n}: unknown parameter {parts[0]!r} (known: {', '.join(sorted(known))})")
        try:
            out[parts[0]] = float(parts[1])
        except ValueError:
            raise SimConfigError(f"{path}:{n}: {parts[0]} value {parts[1]!r} is not a number") from None
    return out


@dataclass(frozen=True)
class EndpointConfig:
    """One simulated vehicle behind one MAVLink port."""

    url: str = "udpin:127.0.0.1:14550"
    system_id: int = 1
    component_id: int = 1
    spray_channel: int = 9
    spray_pwm_threshold_us: int = 1500
    spray_channel_function: int = 0
    """SERVOn_FUNCTION of the spray channel: 0 (Disabled) lets DO_SET_SERVO drive it; with any other
    function ArduPilot refuses DO_SET_SERVO on that channel (MAV_RESULT_FAILED) and the valve stays put."""
    params: CopterParams = field(default_factory=CopterParams)
    boot: BootTimeline = field(default_factory=BootTimeline)
    ekf_origin_at_home: bool = False
    """As a real fleet: the vehicle's EKF origin (the origin of its LOCAL_POSITION_NED, of the targets it takes and
    of GPS_GLOBAL_ORIGIN) is where it boots, its home. False (default): every simulated vehicle shares the field
    frame's origin, which the bridges then need not know."""

    def __post_init__(self) -> None:
        if not 1 <= self.system_id <= 255 or not 0 <= self.component_id <= 255:
            raise SimConfigError(f"MAVLink ids {self.system_id}/{self.component_id} out of range")
        if not self.url.startswith(("udpin:", "udpout:", "tcpin:", "tcp:")):
            raise SimConfigError(f"endpoint url {self.url!r} must be udpin:, udpout:, tcpin: or tcp:")

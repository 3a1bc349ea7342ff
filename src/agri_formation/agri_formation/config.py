"""Formation and mission parameters (SI units, ENU world frame).

Defaults: the paper's scenario (5 drones, 3 m spray radius so 6 m lane spacing,
5 m altitude, 4 m/s cruise of the leader's passes) and the project's (4 m minimum
separation). A detouring drone may fly faster than the cruise instead of slowing
the whole formation: ``max_speed_mps`` 7 m/s and ``max_accel_mps2`` 4 m/s^2 are
within a 20-40 kg spraying multirotor's ability (up to ~10 m/s; 35 deg tilt gives
~6.9 m/s^2). Detours are steep (slope 2.5) and tight (curvature 1.5 1/m): the
time law slows the formation briefly for them (ramping its clock at up to 0.9 per
second), which costs less mission time than the coverage they save (see
``detour_max_curvature_per_m``). Transit and return at 6 m/s, 2 m/s^2; take-off and landing at 2 m/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from agri_formation.errors import FormationConfigError


class OffsetFrame(Enum):
    """How follower offsets are held.

    WORLD: fixed in the world (the paper's rigid form ``x_f = x_l - 2 x_c``): the
    lateral axis is the leader's left normal at the first spray sample and does not
    turn. PATH: the lateral axis is the leader's current left normal (turns with it).
    """

    WORLD = "world"
    PATH = "path"


def lateral_offsets_m(n_drones: int, spacing_m: float) -> tuple[float, ...]:
    """Lateral offsets centred on the leader: multiples of ``spacing_m`` (m).

    5 drones at 6 m give (-12, -6, 0, 6, 12). For an even count the leader
    trajectory is the formation centre line and no drone flies it.
    """
    if n_drones < 1:
        raise FormationConfigError(f"n_drones must be >= 1, got {n_drones}")
    if not (math.isfinite(spacing_m) and spacing_m > 0.0):
        raise FormationConfigError(f"spacing_m must be > 0, got {spacing_m}")
    return tuple(float((i - (n_drones - 1) / 2.0) * spacing_m) for i in range(n_drones))


def _positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise FormationConfigError(f"{name} must be a finite number > 0, got {value}")


@dataclass(frozen=True)
class FormationConfig:
    """Parameters of the fan-out.

    Attributes:
        n_drones: number of drones (drone 0 has the most negative offset).
        spacing_m: lateral spacing, the spray diameter so swaths abut (m).
        frame: offset frame (:class:`OffsetFrame`).
        min_separation_m: minimum distance between any two drones at equal time (m).
        max_speed_mps: speed limit of every drone along its path (m/s).
        max_accel_mps2: acceleration budget of a detour (lateral deformation) (m/s^2).
        detour_slope: largest lateral deviation per metre of leader path (dimensionless;
            1.0 is 45 degrees). Steep, tight detours leave smaller unsprayed wedges
            beside an obstacle; the time law slows the formation for them.
        detour_min_width_m: smallest half-width of a detour's blend along the path (m).
        detour_max_curvature_per_m: largest curvature of a detour's blend (1/m). Tighter
            detours leave less mis-sprayed beside an obstacle and slow the formation
            longer. Planned over/under-spray and mission (with section control, warp rate
            0.9): 1.0: 0.29/0.54 % in 221 s on the paper's simulation field, 0.07/0.09 % in
            202 s on its field-test field; 1.5: 0.27/0.49 % in 234 s, 0.058/0.075 % in
            223 s; 2.0: 0.26/0.52 % in 313 s (over the paper's 239 s), 0.05/0.07 %.
        warp_width_s: smallest half-width of the blend of the formation's slow-down (s).
        warp_rate_per_s: largest rate of change of the slow-down factor (1/s); 0.9 keeps
            every drone within ``max_accel_mps2`` on the paper's fields (3.8 m/s^2 at most),
            1.0 does not (4.5 m/s^2).
        tracking_buffer_m: distance beyond the keep-out surface (R0 + margin) that every
            planned sample keeps (m): detours are planned around R0 + margin + buffer and
            every guarantee check demands clearance >= buffer. The default 0.25 m is about
            six times the SMC controller's largest closed-loop tracking error (~0.04 m in
            the Table-2 bench), so flown paths do not enter a keep-out.
        field_margin_m: how far outside the boundary a drone may fly while spraying (m);
            None takes the field's keep-out margin plus ``tracking_buffer_m``.
        turn_margin_m: how far outside the boundary a drone may fly in the other phases
            of the leader plan (turns) (m); the planner's route turns up to 20 m out.
        dt_s: sample period of the references (s).
        spray_radius_m: radius of a drone's spray disc (m).
        section_control: switch the valve of detouring drones to spray less twice and
            miss less (:mod:`agri_formation.section`); False sprays every detour sample
            over the field.
        clear_lane_weight: how much more a metre of lateral move costs for a drone whose
            lane the keep-out does not block than for a blocked one, when the side each
            blocked drone passes a keep-out on is chosen (the split). 10 (default): the
            drones next to a keep-out hug it on both sides even when that pushes a clear
            neighbour by a little (the water tower: lane 45 by 0.75 m), instead of two
            drones taking a 14.75 m detour over it; planned under-spray on the paper's
            simulation field 0.371 % instead of 0.485 % (1000), mission 233.9 s instead of 233.8 s.
            A neighbour is only ever pushed to keep the minimum separation from a detour.
        section_min_new_fraction: the per-sample rule the section control's search starts
            from: a detouring sample sprays when at least this share of its disc's
            sprayable cells is not yet covered (planned over/under on the paper's
            simulation field: 0.8: 0.44/0.40 %, 0.9: 0.27/0.49 %, 0.95: 0.30/0.46 %; the
            field-test field gives 0.058/0.075 % for all three).
    """

    n_drones: int = 5
    spacing_m: float = 6.0
    frame: OffsetFrame = OffsetFrame.WORLD
    min_separation_m: float = 4.0
    max_speed_mps: float = 7.0
    max_accel_mps2: float = 4.0
    detour_slope: float = 2.5
    detour_min_width_m: float = 1.0
    detour_max_curvature_per_m: float = 1.5
    warp_width_s: float = 2.0
    warp_rate_per_s: float = 0.9
    tracking_buffer_m: float = 0.25
    field_margin_m: float | None = None
    turn_margin_m: float = 20.0
    dt_s: float = 0.01
    spray_radius_m: float = 3.0
    section_control: bool = True
    section_min_new_fraction: float = 0.9
    clear_lane_weight: float = 10.0

    def __post_init__(self) -> None:
        lateral_offsets_m(self.n_drones, self.spacing_m)
        if not isinstance(self.frame, OffsetFrame):
            raise FormationConfigError(f"frame must be 'world' or 'path', got {self.frame!r}")
        for name in ("min_separation_m", "max_speed_mps", "max_accel_mps2", "detour_slope",
                     "detour_min_width_m", "detour_max_curvature_per_m", "turn_margin_m", "warp_width_s",
                     "warp_rate_per_s", "dt_s", "spray_radius_m", "clear_lane_weight"):
            _positive(name, float(getattr(self, name)))
        if self.spacing_m < self.min_separation_m and self.n_drones > 1:
            raise FormationConfigError(
                f"spacing_m {self.spacing_m} is below min_separation_m {self.min_separation_m}"
            )
        if not (math.isfinite(self.tracking_buffer_m) and self.tracking_buffer_m >= 0.0):
            raise FormationConfigError(f"tracking_buffer_m must be >= 0, got {self.tracking_buffer_m}")
        if self.field_margin_m is not None and not (
            math.isfinite(self.field_margin_m) and self.field_margin_m >= 0.0
        ):
            raise FormationConfigError(f"field_margin_m must be >= 0, got {self.field_margin_m}")
        if not 0.0 <= self.section_min_new_fraction <= 1.0:
            raise FormationConfigError(
                f"section_min_new_fraction must be in [0, 1], got {self.section_min_new_fraction}"
            )

    @property
    def offsets_m(self) -> tuple[float, ...]:
        """Lateral offsets of the drones (m)."""
        return lateral_offsets_m(self.n_drones, self.spacing_m)


@dataclass(frozen=True)
class MissionConfig:
    """Mission wrap parameters: homes, altitude and the transit legs.

    Attributes:
        homes_xy_m: (n, 2) home positions on the ground (ENU, m); empty means the
            default line: ``home_y_m``, spaced ``home_spacing_m`` along x, centred on
            the leader's first position.
        home_y_m: y of the default home line, south of the field (m).
        home_spacing_m: spacing of the default homes (m); >= the minimum separation.
        altitude_m: spray and transit altitude above ground (m).
        climb_speed_mps: vertical speed of take-off and landing (m/s).
        transit_speed_mps: cruise speed of the transit and return legs (m/s).
        accel_mps2: acceleration of take-off, landing, transit and return (m/s^2).
        desync_tolerance_s: how late (s) one drone may run on a transit or return leg while
            every pair keeps ``desync_separation_m``: each leg flies at the highest speed
            (down to 1 m/s) at which that holds, and the fastest such route is chosen. The
            separation check holds at equal time; this is for a drone out of step (a radio
            drop before the fleet hold catches it). 0 (the default) flies every leg at the
            transit speed. Real fleets: 1.0.
        desync_separation_m: the separation kept while one drone runs late (m).
    """

    homes_xy_m: tuple[tuple[float, float], ...] = field(default=())
    home_y_m: float = -10.0
    home_spacing_m: float = 8.0
    altitude_m: float = 5.0
    climb_speed_mps: float = 2.0
    transit_speed_mps: float = 6.0
    accel_mps2: float = 2.0
    desync_tolerance_s: float = 0.0
    desync_separation_m: float = 4.0

    def __post_init__(self) -> None:
        for name in ("home_spacing_m", "altitude_m", "climb_speed_mps", "transit_speed_mps", "accel_mps2",
                     "desync_separation_m"):
            _positive(name, float(getattr(self, name)))
        if not (math.isfinite(self.desync_tolerance_s) and self.desync_tolerance_s >= 0.0):
            raise FormationConfigError(f"desync_tolerance_s must be >= 0, got {self.desync_tolerance_s}")
        if not math.isfinite(self.home_y_m):
            raise FormationConfigError(f"home_y_m must be finite, got {self.home_y_m}")
        homes = np.asarray(self.homes_xy_m, dtype=np.float64)
        if homes.size and (homes.ndim != 2 or homes.shape[1] != 2 or not np.all(np.isfinite(homes))):
            raise FormationConfigError(f"homes_xy_m must be finite (x, y) pairs, got {self.homes_xy_m!r}")

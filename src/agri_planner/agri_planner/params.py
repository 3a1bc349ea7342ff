"""planner_node parameters: names, types, defaults, descriptions, and their conversion
to a :class:`PlannerConfig` (ROS-free, so it is unit-tested and type-checked).

Defaults are the paper scenario's: Table 1 gains, 5 drones, spray radius 3 m (30 m
swath), 5 m altitude; cruise 4.0 m/s and 2.0 m/s^2 (the paper gives neither; typical
of a 20-40 kg spraying multirotor), 100 Hz samples (the control rate).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from agri_planner.apf import ApfConfig
from agri_planner.planner import Method, PlannerConfig
from agri_planner.route import RouteConfig
from agri_planner.timelaw import TimeLawConfig

ParamValue = bool | int | float | str


@dataclass(frozen=True)
class ParamSpec:
    """One node parameter: name, default (its type is the parameter type), description."""

    name: str
    default: ParamValue
    description: str


_A, _R, _T = ApfConfig(), RouteConfig(), TimeLawConfig()

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("field_file", "", "field file (.yaml local ENU m, .geojson WGS84); empty: the paper's simulation field"),
    ParamSpec("method", Method.APF.value, "path method between route targets: apf, apf_classic or astar"),
    ParamSpec("n_drones", _R.n_drones, "drones in the formation (swath = n_drones * 2 * spray_radius_m)"),
    ParamSpec("spray_radius_m", _R.spray_radius_m, "spray disc radius of one drone (m)"),
    ParamSpec("pass_angle_deg", math.nan, "pass direction from +x east (deg); NaN: automatic (fewest turns)"),
    ParamSpec("turn_margin_m", _R.turn_margin_m, "how far outside the field turns may go (m)"),
    ParamSpec("altitude_m", _T.altitude_m, "flight altitude (m, ENU z)"),
    ParamSpec("speed_mps", _T.speed_mps, "cruise speed along the path (m/s)"),
    ParamSpec("turn_speed_mps", _T.turn_speed_mps,
              "speed cap in the turns (m/s); 0: the cruise speed (MAVLink fleets: 2, drones in trail)"),
    ParamSpec("turn_cap_from_deg", _T.turn_cap_from_deg,
              "the turn cap applies where the heading is more than this from the passes (deg); 0: everywhere "
              "(MAVLink fleets: 48 = acos(4 m / 6 m))"),
    ParamSpec("accel_mps2", _T.accel_mps2, "bound on the total acceleration (m/s^2)"),
    ParamSpec("dt_s", _T.dt_s, "trajectory sample period (s)"),
    ParamSpec("apf_Rp_m", _A.Rp_m, "APF formation radius Rp: a1 within, a2 beyond (m)"),
    ParamSpec("apf_rho0_m", _A.rho0_m, "APF repulsive band width rho0 beyond the keep-out (m)"),
    ParamSpec("apf_b", _A.b, "APF repulsive gain b"),
    ParamSpec("apf_a1", _A.a1, "APF attractive gain a1 (within Rp)"),
    ParamSpec("apf_a2", _A.a2, "APF attractive gain a2 (beyond Rp)"),
    ParamSpec("apf_delta_m", _A.delta_m, "APF fixed step delta (m)"),
    ParamSpec("apf_mu", _A.mu, "loop-force scale mu (not in the paper)"),
    ParamSpec("frame_id", "map", "frame of the published messages"),
)


def defaults() -> dict[str, ParamValue]:
    """Parameter name -> default."""
    return {p.name: p.default for p in PARAMS}


def planner_config(values: Mapping[str, ParamValue]) -> PlannerConfig:
    """PlannerConfig from parameter values (raises PlannerConfigError / ApfConfigError)."""
    v = {**defaults(), **values}
    angle_deg = float(v["pass_angle_deg"])
    return PlannerConfig(
        route=RouteConfig(
            n_drones=int(v["n_drones"]), spray_radius_m=float(v["spray_radius_m"]),
            pass_angle_rad=None if math.isnan(angle_deg) else math.radians(angle_deg),
            turn_margin_m=float(v["turn_margin_m"]),
        ),
        apf=ApfConfig(
            Rp_m=float(v["apf_Rp_m"]), rho0_m=float(v["apf_rho0_m"]), b=float(v["apf_b"]), a1=float(v["apf_a1"]),
            a2=float(v["apf_a2"]), delta_m=float(v["apf_delta_m"]), mu=float(v["apf_mu"]),
            goal_tolerance_m=max(float(v["apf_delta_m"]), _A.goal_tolerance_m),
        ),
        time_law=TimeLawConfig(
            speed_mps=float(v["speed_mps"]), accel_mps2=float(v["accel_mps2"]), dt_s=float(v["dt_s"]),
            altitude_m=float(v["altitude_m"]), turn_speed_mps=float(v["turn_speed_mps"]),
            turn_cap_from_deg=float(v["turn_cap_from_deg"]),
        ),
        method=Method.parse(str(v["method"])),
    )

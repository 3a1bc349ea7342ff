"""The formation node's parameters: one table of names, defaults and descriptions, and
the build of the core configs from parameter values (ROS-free, so it is unit-tested).

Defaults follow :class:`FormationConfig` and :class:`MissionConfig`. ``field_file``
empty means the field comes from ``/fleet/field`` (the planner publishes it transient
local); a path loads a field file instead. ``field_margin_m`` < 0 takes the field's
keep-out margin. ``homes_x_m`` and ``homes_y_m`` empty give the default home line.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from agri_formation.config import FormationConfig, MissionConfig, OffsetFrame
from agri_formation.errors import FormationConfigError


@dataclass(frozen=True)
class ParamSpec:
    """One ROS parameter: name, default (its type is the parameter's type), description."""

    name: str
    default: object
    description: str
    read_only: bool = False


_F = FormationConfig()
_M = MissionConfig()

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("n_drones", _F.n_drones, "number of drones; topics /drone_<i>/... for i < n_drones", True),
    ParamSpec("spacing_m", _F.spacing_m, "lateral spacing of the lanes, the spray diameter (m)"),
    ParamSpec("frame", _F.frame.value, "offset frame: 'world' (rigid, the paper's) or 'path' (turns with heading)"),
    ParamSpec("min_separation_m", _F.min_separation_m, "minimum distance between two drones at equal time (m)"),
    ParamSpec("max_speed_mps", _F.max_speed_mps, "speed limit of every drone (m/s)"),
    ParamSpec("max_accel_mps2", _F.max_accel_mps2, "acceleration budget of a detour (m/s^2)"),
    ParamSpec("field_margin_m", -1.0,
              "distance a spraying drone may fly outside the boundary (m); < 0: keep-out margin + tracking buffer"),
    ParamSpec("turn_margin_m", _F.turn_margin_m, "distance a turning drone may fly outside the boundary (m)"),
    ParamSpec("spray_radius_m", _F.spray_radius_m, "radius of a drone's spray disc (m)"),
    ParamSpec("detour_max_curvature_per_m", _F.detour_max_curvature_per_m,
              "largest curvature of a detour's blend (1/m): tighter leaves less unsprayed, flies slower"),
    ParamSpec("section_control", _F.section_control,
              "section control of detouring drones' valves (fewer cells sprayed twice or missed)"),
    ParamSpec("section_min_new_fraction", _F.section_min_new_fraction,
              "section control's per-sample start: a detouring sample sprays when this share of its disc is "
              "still unsprayed"),
    ParamSpec("field_file", "", "field file (YAML/GeoJSON); empty: use /fleet/field"),
    ParamSpec("homes_x_m", [0.0], "home x per drone (m); [] or one value: default home line"),
    ParamSpec("homes_y_m", [0.0], "home y per drone (m); [] or one value: default home line"),
    ParamSpec("home_y_m", _M.home_y_m, "y of the default home line, south of the field (m)"),
    ParamSpec("home_spacing_m", _M.home_spacing_m, "spacing of the default homes (m)"),
    ParamSpec("altitude_m", _M.altitude_m, "spray and transit altitude (m)"),
    ParamSpec("transit_speed_mps", _M.transit_speed_mps, "speed of transit and return legs (m/s)"),
    ParamSpec("desync_tolerance_s", _M.desync_tolerance_s,
              "transit and return: how late (s) one drone may run while every pair keeps desync_separation_m "
              "(routes abreast, legs slowed where needed); 0: off. Real fleets: 1.0"),
    ParamSpec("desync_separation_m", _M.desync_separation_m, "separation kept while one drone runs late (m)"),
)


def build_configs(values: Mapping[str, object]) -> tuple[FormationConfig, MissionConfig]:
    """Core configs from parameter values (raises FormationConfigError with the reason)."""
    try:
        frame = OffsetFrame(str(values["frame"]))
    except ValueError as exc:
        raise FormationConfigError(f"frame must be 'world' or 'path', got {values['frame']!r}") from exc
    hx = [float(v) for v in values["homes_x_m"]]  # type: ignore[attr-defined]
    hy = [float(v) for v in values["homes_y_m"]]  # type: ignore[attr-defined]
    n = int(values["n_drones"])  # type: ignore[call-overload]
    homes: tuple[tuple[float, float], ...] = ()
    if len(hx) > 1 or len(hy) > 1:
        if len(hx) != n or len(hy) != n:
            raise FormationConfigError(f"homes_x_m and homes_y_m need {n} values each, got {len(hx)} and {len(hy)}")
        homes = tuple(zip(hx, hy, strict=True))
    margin = float(values["field_margin_m"])  # type: ignore[arg-type]
    fcfg = FormationConfig(
        n_drones=n, spacing_m=float(values["spacing_m"]), frame=frame,  # type: ignore[arg-type]
        min_separation_m=float(values["min_separation_m"]),  # type: ignore[arg-type]
        max_speed_mps=float(values["max_speed_mps"]),  # type: ignore[arg-type]
        max_accel_mps2=float(values["max_accel_mps2"]),  # type: ignore[arg-type]
        field_margin_m=None if margin < 0 else margin,
        turn_margin_m=float(values["turn_margin_m"]),  # type: ignore[arg-type]
        spray_radius_m=float(values["spray_radius_m"]),  # type: ignore[arg-type]
        detour_max_curvature_per_m=float(values["detour_max_curvature_per_m"]),  # type: ignore[arg-type]
        section_control=bool(values["section_control"]),
        section_min_new_fraction=float(values["section_min_new_fraction"]),  # type: ignore[arg-type]
    )
    mcfg = MissionConfig(
        homes_xy_m=homes, home_y_m=float(values["home_y_m"]),  # type: ignore[arg-type]
        home_spacing_m=float(values["home_spacing_m"]),  # type: ignore[arg-type]
        altitude_m=float(values["altitude_m"]),  # type: ignore[arg-type]
        transit_speed_mps=float(values["transit_speed_mps"]),  # type: ignore[arg-type]
        desync_tolerance_s=float(values["desync_tolerance_s"]),  # type: ignore[arg-type]
        desync_separation_m=float(values["desync_separation_m"]),  # type: ignore[arg-type]
    )
    if n > 1 and mcfg.home_spacing_m < fcfg.min_separation_m and not homes:
        raise FormationConfigError(
            f"home_spacing_m {mcfg.home_spacing_m} is below min_separation_m {fcfg.min_separation_m}"
        )
    return fcfg, mcfg

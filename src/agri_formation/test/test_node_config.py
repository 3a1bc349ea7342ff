"""The node's parameter table and its shipped parameter file build valid core configs."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml

from agri_formation.config import OffsetFrame
from agri_formation.errors import FormationConfigError
from agri_formation.node_config import PARAMS, build_configs

CONFIG = Path(__file__).resolve().parents[1] / "config" / "formation.yaml"


def _defaults(**over: Any) -> dict[str, Any]:
    values = {p.name: p.default for p in PARAMS}
    values.update(over)
    return values


def test_parameter_file_lists_every_parameter_and_builds() -> None:
    values = yaml.safe_load(CONFIG.read_text(encoding="utf-8"))["formation"]["ros__parameters"]
    assert set(values) == {p.name for p in PARAMS}
    fcfg, mcfg = build_configs(values)
    assert fcfg.offsets_m == (-12.0, -6.0, 0.0, 6.0, 12.0)
    assert fcfg.frame is OffsetFrame.WORLD
    assert mcfg.home_y_m == -10.0
    assert mcfg.homes_xy_m == ()


def test_homes_given_per_drone() -> None:
    _, mcfg = build_configs(_defaults(homes_x_m=[0.0, 8.0, 16.0, 24.0, 32.0], homes_y_m=[-10.0] * 5))
    assert mcfg.homes_xy_m[4] == (32.0, -10.0)


@pytest.mark.parametrize(("over", "match"), [
    ({"spacing_m": 0.0}, "spacing_m"),
    ({"spacing_m": -6.0}, "spacing_m"),
    ({"frame": "body"}, "frame"),
    ({"homes_x_m": [0.0, 1.0], "homes_y_m": [0.0, 1.0]}, "5 values"),
    ({"home_spacing_m": 2.0}, "home_spacing_m"),
    ({"min_separation_m": float("nan")}, "min_separation_m"),
    ({"section_min_new_fraction": 1.5}, "section_min_new_fraction"),
    ({"detour_max_curvature_per_m": 0.0}, "detour_max_curvature_per_m"),
])
def test_bad_parameters_are_refused_with_the_reason(over: dict[str, Any], match: str) -> None:
    with pytest.raises(FormationConfigError, match=match):
        build_configs(_defaults(**over))

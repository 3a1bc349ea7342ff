"""Field model and YAML loader: the paper's scenarios and every bad input."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from shapely.geometry import Polygon

from agri_common.errors import FieldError
from agri_common.field import Field, Obstacle, field_from_dict, load_field

CONFIG = Path(__file__).resolve().parents[2] / "agri_planner" / "config"
RECT = [[0, 0], [150, 0], [150, 90], [0, 90]]


def _write(tmp_path: Path, text: str, name: str = "field.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_paper_simulation_field_loads() -> None:
    f = load_field(CONFIG / "paper_sim_field.yaml")
    assert f.area_m2 == pytest.approx(13_500.0)
    assert f.bounds_m == (0.0, 0.0, 150.0, 90.0)
    assert {ob.name: (ob.center_m, ob.radius_m) for ob in f.obstacles} == {
        "tree": ((20.0, 3.0), 3.0), "water_tower": ((60.0, 57.0), 7.5), "pylon": ((120.0, 85.0), 5.0),
    }
    assert f.keepout_margin_m == 1.0


def test_paper_field_test_field_loads() -> None:
    f = load_field(CONFIG / "paper_field_test.yaml")
    assert [ob.center_m for ob in f.obstacles] == [(22.0, 40.0), (68.0, 61.0), (95.0, 82.0)]
    assert all(ob.radius_m == 1.5 for ob in f.obstacles)


def test_clearance_is_signed_distance_to_keepout() -> None:
    f = load_field(CONFIG / "paper_sim_field.yaml")
    pts = np.array([[60.0, 57.0 + 8.5], [60.0, 57.0], [60.0, 40.0]])
    np.testing.assert_allclose(f.clearance_m(pts), [0.0, -8.5, 17.0 - 8.5])


BAD_YAML = {
    "does not parse": ("boundary: [[0, 0], [1, 0]\nobstacles: {", "not valid YAML"),
    "fewer than 3 vertices": ("boundary: [[0, 0], [150, 0]]", "at least 3 vertices"),
    "self-intersecting": ("boundary: [[0, 0], [150, 90], [150, 0], [0, 90]]", "not a simple polygon"),
    "NaN": ("boundary: [[0, 0], [150, .nan], [150, 90], [0, 90]]", "NaN or inf"),
    "inf": ("boundary: [[0, 0], [150, 0], [150, 90], [0, 90]]\n"
            "obstacles: [{name: t, center: [.inf, 3], radius_m: 3}]", "NaN or inf"),
    "zero radius": ("boundary: [[0, 0], [150, 0], [150, 90], [0, 90]]\n"
                    "obstacles: [{name: t, center: [20, 3], radius_m: 0}]", "radius_m must be > 0"),
    "negative radius": ("boundary: [[0, 0], [150, 0], [150, 90], [0, 90]]\n"
                        "obstacles: [{name: t, center: [20, 3], radius_m: -1}]", "radius_m must be > 0"),
    "obstacle wholly outside": ("boundary: [[0, 0], [150, 0], [150, 90], [0, 90]]\n"
                                "obstacles: [{name: far, center: [400, 3], radius_m: 3}]", "wholly outside"),
    "keep-outs close the field": (
        "boundary: [[0, 0], [150, 0], [150, 90], [0, 90]]\n"
        "obstacles: [{name: a, center: [75, 0], radius_m: 30}, {name: b, center: [75, 50], radius_m: 30},"
        " {name: c, center: [75, 95], radius_m: 20}]", "overlap and close the field"),
    "keep-outs cover the field": (
        "boundary: [[0, 0], [10, 0], [10, 10], [0, 10]]\n"
        "obstacles: [{name: a, center: [5, 5], radius_m: 9}]", "cover the whole field"),
    "unknown key": ("boundary: [[0, 0], [150, 0], [150, 90]]\nobstacle: []", "unknown key"),
    "missing boundary": ("obstacles: []", "missing 'boundary'"),
    "not a mapping": ("- 1\n- 2", "top level must be a mapping"),
}


@pytest.mark.parametrize("case", list(BAD_YAML))
def test_bad_yaml_names_file_and_problem(tmp_path: Path, case: str) -> None:
    text, problem = BAD_YAML[case]
    path = _write(tmp_path, text)
    with pytest.raises(FieldError) as info:
        load_field(path)
    message = str(info.value)
    assert str(path) in message
    assert problem in message
    assert "\n" not in message.strip()


def test_missing_file_is_a_field_error(tmp_path: Path) -> None:
    with pytest.raises(FieldError, match="cannot read"):
        load_field(tmp_path / "absent.yaml")


def test_single_keepout_clipping_a_corner_is_allowed() -> None:
    f = field_from_dict({"boundary": RECT, "obstacles": [{"name": "c", "center": [1, 1], "radius_m": 2}]})
    assert len(f.obstacles) == 1


def test_overlapping_keepouts_that_leave_the_field_open_are_allowed() -> None:
    f = field_from_dict({"boundary": RECT, "obstacles": [
        {"name": "a", "center": [70, 45], "radius_m": 5}, {"name": "b", "center": [78, 45], "radius_m": 5}]})
    assert len(f.obstacles) == 2


def test_yaml_ring_may_repeat_first_vertex() -> None:
    f = field_from_dict({"boundary": [*RECT, RECT[0]]})
    assert f.area_m2 == pytest.approx(13_500.0)


@given(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3), st.floats(0.01, 50))
def test_obstacle_keeps_finite_centre_and_positive_radius(x: float, y: float, r: float) -> None:
    ob = Obstacle("o", (x, y), r)
    assert ob.keepout_radius_m(1.0) == pytest.approx(r + 1.0)
    with pytest.raises(FieldError):
        Obstacle("o", (x, math.nan), r)
    with pytest.raises(FieldError):
        Obstacle("o", (x, y), -r)


def test_field_rejects_negative_margin() -> None:
    with pytest.raises(FieldError, match="keepout_margin_m"):
        Field(boundary=Polygon(RECT), keepout_margin_m=-1.0)

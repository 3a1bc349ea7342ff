"""GeoJSON loader: the shipped field-test example matches its YAML twin; bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_common.errors import FieldError
from agri_common.field import GeoOrigin, load_field
from agri_common.geojson import enu_to_lla, field_from_geojson, lla_to_enu

CONFIG = Path(__file__).resolve().parents[2] / "agri_planner" / "config"


def test_shipped_geojson_matches_yaml_within_centimetres() -> None:
    geo = load_field(CONFIG / "paper_field_test.geojson")
    yml = load_field(CONFIG / "paper_field_test.yaml")
    assert geo.origin is not None
    assert geo.origin.lat_deg == pytest.approx(34.801)
    np.testing.assert_allclose(
        np.asarray(geo.boundary.exterior.coords), np.asarray(yml.boundary.exterior.coords), atol=0.01
    )
    assert [o.name for o in geo.obstacles] == [o.name for o in yml.obstacles]
    for a, b in zip(geo.obstacles, yml.obstacles, strict=True):
        np.testing.assert_allclose(a.center_m, b.center_m, atol=0.01)
        assert a.radius_m == b.radius_m
    assert geo.area_m2 == pytest.approx(yml.area_m2, rel=1e-5)


def test_one_metre_north_and_east_at_the_origin() -> None:
    origin = GeoOrigin(lat_deg=45.0, lon_deg=7.0)
    # WGS84 meridian and prime-vertical radii of curvature at 45 deg latitude.
    a, e2 = 6378137.0, 6.69437999014e-3
    s2 = np.sin(np.radians(45.0)) ** 2
    m_lat = a * (1 - e2) / (1 - e2 * s2) ** 1.5 * np.pi / 180
    m_lon = a / np.sqrt(1 - e2 * s2) * np.cos(np.radians(45.0)) * np.pi / 180
    enu = lla_to_enu(np.array([7.0, 7.0 + 1e-4]), np.array([45.0 + 1e-4, 45.0]), origin)
    np.testing.assert_allclose(enu[0], [0.0, 1e-4 * m_lat], atol=1e-3)
    np.testing.assert_allclose(enu[1], [1e-4 * m_lon, 0.0], atol=1e-3)


@settings(max_examples=25, deadline=None)
@given(st.floats(-60, 60), st.floats(-170, 170), st.floats(-500, 500), st.floats(-500, 500))
def test_enu_round_trip(lat: float, lon: float, e: float, n: float) -> None:
    origin = GeoOrigin(lat, lon)
    ll = enu_to_lla(np.array([[e, n]]), origin)
    np.testing.assert_allclose(lla_to_enu(ll[:, 0], ll[:, 1], origin), [[e, n]], atol=1e-4)


def _fc(ring: list[list[float]], obstacles: list[dict[str, object]] | None = None) -> dict[str, object]:
    feats: list[dict[str, object]] = [
        {"type": "Feature", "properties": {"role": "boundary"}, "geometry": {"type": "Polygon", "coordinates": [ring]}}
    ]
    for props in obstacles or []:
        coords = props.pop("coords")
        feats.append({"type": "Feature", "properties": {"role": "obstacle", **props},
                      "geometry": {"type": "Point", "coordinates": coords}})
    return {"type": "FeatureCollection", "features": feats}


RING = [[7.0, 45.0], [7.002, 45.0], [7.002, 45.001], [7.0, 45.001], [7.0, 45.0]]

BAD_GEOJSON = {
    "open ring": (_fc(RING[:-1]), "ring is open"),
    "self-intersecting": (_fc([[7.0, 45.0], [7.002, 45.001], [7.002, 45.0], [7.0, 45.001], [7.0, 45.0]]),
                          "not a simple polygon"),
    "no boundary": ({"type": "FeatureCollection", "features": []}, "exactly one Polygon"),
    "not a collection": ({"type": "Feature"}, "FeatureCollection"),
    "obstacle without radius": (_fc(RING, [{"name": "p", "coords": [7.001, 45.0005]}]), "radius_m"),
    "zero radius": (_fc(RING, [{"name": "p", "radius_m": 0, "coords": [7.001, 45.0005]}]), "radius_m must be > 0"),
    "obstacle outside": (_fc(RING, [{"name": "p", "radius_m": 2, "coords": [8.0, 45.0005]}]), "wholly outside"),
    "latitude out of range": (_fc([[7.0, 95.0], [7.002, 45.0], [7.002, 45.001], [7.0, 95.0]]), "lon/lat range"),
}


@pytest.mark.parametrize("case", list(BAD_GEOJSON))
def test_bad_geojson_names_file_and_problem(tmp_path: Path, case: str) -> None:
    data, problem = BAD_GEOJSON[case]
    path = tmp_path / "field.geojson"
    path.write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(FieldError) as info:
        load_field(path)
    assert str(path) in str(info.value)
    assert problem in str(info.value)


def test_geojson_that_does_not_parse(tmp_path: Path) -> None:
    path = tmp_path / "broken.geojson"
    path.write_text('{"type": "FeatureCollection", "features": [', encoding="utf-8")
    with pytest.raises(FieldError, match="not valid JSON"):
        load_field(path)


def test_nan_in_geojson_is_rejected() -> None:
    with pytest.raises(FieldError, match="NaN"):
        field_from_geojson(_fc([[7.0, 45.0], [float("nan"), 45.0], [7.002, 45.001], [7.0, 45.0]]), "x.geojson")


def test_explicit_origin_shifts_the_frame() -> None:
    f = field_from_geojson(_fc(RING), origin=GeoOrigin(45.0, 6.999))
    assert f.bounds_m[0] > 70.0  # 0.001 deg of longitude at 45 deg is about 79 m

"""The geofence a bridge uploads: its geometry and the mission-protocol upload."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given
from hypothesis import strategies as st
from shapely.geometry import Polygon

from agri_common.field import load_field
from agri_common.geojson import lla_to_enu
from agri_mavlink_bridge.errors import FenceError
from agri_mavlink_bridge.fence import (
    MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
    MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
    MAX_POLYGON_VERTICES,
    FenceConfig,
    FenceItem,
    fence_for,
)
from agri_mavlink_bridge.fence_upload import FenceUpload, MissionCount, MissionItem, UploadState

GEO_FIELD = Path(__file__).resolve().parents[2] / "agri_planner" / "config" / "paper_field_test.geojson"


def _track() -> np.ndarray:
    """Home 10 m south, passes along x at y = 3..87, turns 15 m outside the field, back home."""
    pts = [(75.0, -10.0)]
    for k, y in enumerate(np.arange(3.0, 90.0, 6.0)):
        xs = (-15.0, 165.0) if k % 2 == 0 else (165.0, -15.0)
        pts += [(xs[0], y), (xs[1], y)]
    pts.append((75.0, -10.0))
    line = shapely.LineString(pts)
    return np.array([line.interpolate(d).coords[0] for d in np.arange(0.0, line.length, 0.5)])


def test_fence_of_the_field_test_field_holds_the_plan_and_fences_each_pole() -> None:
    fld = load_field(GEO_FIELD)
    assert fld.origin is not None
    track = _track()
    pole_free = track[np.all([np.hypot(track[:, 0] - o.center_m[0], track[:, 1] - o.center_m[1]) > 3.0
                              for o in fld.obstacles], axis=0)]
    fence = fence_for(fld, fld.origin, pole_free)
    poly = Polygon(fence.inclusion_enu_m)
    assert poly.is_valid
    assert poly.exterior.is_ccw
    assert poly.contains(fld.boundary)
    assert np.all(shapely.contains_xy(poly, pole_free[:, 0], pole_free[:, 1]))
    assert poly.exterior.distance(shapely.MultiPoint(pole_free)) >= 10.0 - 1e-6  # the inclusion margin
    vertices = [i for i in fence.items if i.command == MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION]
    circles = [i for i in fence.items if i.command == MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION]
    assert fence.items[:len(vertices)] == tuple(vertices), "the polygon's vertices first, then the circles"
    assert {v.param1 for v in vertices} == {float(len(vertices))}
    assert [c.param1 for c in circles] == [o.radius_m + 0.5 for o in fld.obstacles]
    # the items are where the field frame says, to the degE7 quantisation
    lat = np.array([i.lat_e7 for i in fence.items]) * 1e-7
    lon = np.array([i.lon_e7 for i in fence.items]) * 1e-7
    back = lla_to_enu(lon, lat, fld.origin)
    want = np.vstack([fence.inclusion_enu_m, [o.center_m for o in fld.obstacles]])
    assert np.allclose(back, want, atol=0.02)


def test_a_plan_that_would_breach_its_own_fence_is_refused() -> None:
    fld = load_field(GEO_FIELD)
    assert fld.origin is not None
    pole = fld.obstacles[0]
    through = np.array([[pole.center_m[0] - 10.0, pole.center_m[1]], [pole.center_m[0] + 1.8, pole.center_m[1]]])
    with pytest.raises(FenceError, match=f"drone 2: planned sample 1 .*'{pole.name}'"):
        fence_for(fld, fld.origin, through, source="drone 2")
    with pytest.raises(FenceError, match="non-empty"):
        fence_for(fld, fld.origin, np.zeros((0, 2)))
    with pytest.raises(FenceError, match="inclusion_margin_m"):
        FenceConfig(inclusion_margin_m=0.0)


@given(st.lists(st.tuples(st.floats(-300.0, 300.0), st.floats(-300.0, 300.0)), min_size=1, max_size=400))
def test_any_track_lies_inside_its_fence(points: list[tuple[float, float]]) -> None:
    fld = load_field(GEO_FIELD)
    assert fld.origin is not None
    track = np.array(points)
    far = np.all([np.hypot(track[:, 0] - o.center_m[0], track[:, 1] - o.center_m[1]) > o.radius_m + 0.6
                  for o in fld.obstacles], axis=0)
    if not far.any():
        return
    fence = fence_for(fld, fld.origin, track[far])
    poly = Polygon(fence.inclusion_enu_m)
    assert len(fence.inclusion_enu_m) <= MAX_POLYGON_VERTICES
    assert np.all(shapely.contains_xy(poly, track[far, 0], track[far, 1]))


def _items(n: int) -> tuple[FenceItem, ...]:
    return tuple(FenceItem(MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, float(n), 347512000 + k, 1136205000)
                 for k in range(n))


def test_upload_sends_each_requested_item_and_ends_on_the_ack() -> None:
    up = FenceUpload(_items(3))
    assert up.start(0.0) == MissionCount(3)
    for seq in range(3):
        sent = up.on_request(seq, 1, 0.1 * seq)
        assert isinstance(sent, MissionItem)
        assert sent.seq == seq
        assert sent.item == up.items[seq]
    assert up.on_request(0, 0, 0.5) is None, "a request of the ordinary mission is not ours"
    up.on_ack(0, 1)
    assert up.state is UploadState.DONE


def test_upload_restarts_when_the_vehicle_goes_quiet_and_fails_after_its_retries() -> None:
    up = FenceUpload(_items(2), step_timeout_s=1.0, retries=2)
    up.start(0.0)
    assert up.on_request(0, 1, 0.5) is not None
    assert up.tick(1.0) is None
    assert up.tick(1.6) == MissionCount(2), "quiet for a step: the count again"
    assert up.tick(2.7) == MissionCount(2)
    assert up.tick(3.8) is None
    assert up.state is UploadState.FAILED
    assert "no answer" in up.reason


@pytest.mark.parametrize(("steps", "reason"), [
    ([("req", 0), ("ack", 4)], "NO_SPACE"),
    ([("req", 0), ("ack", 0)], "after 1 of 2"),
    ([("req", 5)], "item 5 of 2"),
])
def test_upload_fails_with_the_vehicles_reason(steps: list[tuple[str, int]], reason: str) -> None:
    up = FenceUpload(_items(2))
    up.start(0.0)
    for kind, value in steps:
        if kind == "req":
            up.on_request(value, 1, 0.1)
        else:
            up.on_ack(value, 1)
    assert up.state is UploadState.FAILED
    assert reason in up.reason

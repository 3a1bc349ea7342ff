"""The vehicle frame: where a vehicle's EKF origin lies in the field frame."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from agri_common.field import GeoOrigin
from agri_common.geojson import enu_to_lla
from agri_mavlink_bridge.config import BridgeConfig
from agri_mavlink_bridge.errors import BridgeConfigError
from agri_mavlink_bridge.setpoints import hold_target, position_target
from agri_mavlink_bridge.vehicle_frame import VehicleFrame

FIELD = GeoOrigin(34.7512, 113.6205, 100.0)


def _origin_e7(east_m: float, north_m: float) -> tuple[int, int]:
    lon, lat = enu_to_lla(np.array([[east_m, north_m]]), FIELD)[0]
    return round(lat * 1e7), round(lon * 1e7)


def test_without_a_field_origin_the_frames_are_one() -> None:
    f = VehicleFrame()
    assert f.known
    assert not f.needs_origin
    assert f.on_origin(*_origin_e7(50.0, 0.0)) is None
    assert np.array_equal(f.to_field(np.array([1.0, 2.0, 3.0])), [1.0, 2.0, 3.0])


@given(st.floats(-2000.0, 2000.0), st.floats(-2000.0, 2000.0), st.floats(-5.0, 5.0), st.floats(0.0, 3.0))
def test_offset_is_the_ekf_origin_in_the_field_frame(east_m: float, north_m: float, up_m: float,
                                                     height_m: float) -> None:
    f = VehicleFrame(FIELD)
    assert not f.known
    assert f.needs_origin
    message = f.on_origin(*_origin_e7(east_m, north_m))
    assert message is not None
    assert "set" in message
    assert not f.known, "the vertical offset is still to come"
    # on the ground at home: local up up_m (baro and EKF origin height), height above home 0; then any height
    f.on_ground_height(up_m + height_m, height_m, armed=False)
    assert f.known
    assert f.offset_enu_m[0:2] == pytest.approx([east_m, north_m], abs=0.015)  # degE7: 1.1 cm
    assert f.offset_enu_m[2] == pytest.approx(-up_m, abs=1e-9)
    p = np.array([east_m + 3.0, north_m - 4.0, 7.0])
    assert np.allclose(f.to_field(f.to_vehicle(p)), p)


def test_vertical_offset_is_kept_in_flight_and_taken_on_the_ground() -> None:
    f = VehicleFrame(FIELD)
    f.on_origin(*_origin_e7(10.0, 10.0))
    f.on_ground_height(0.4, 0.0, armed=False)
    f.on_ground_height(5.9, 5.0, armed=True)  # in flight: baro drift and message skew are not taken
    assert f.offset_enu_m[2] == pytest.approx(-0.4)
    f.on_ground_height(0.2, 0.0, armed=False)  # landed again: the ground is measured again
    assert f.offset_enu_m[2] == pytest.approx(-0.2)
    g = VehicleFrame(FIELD)
    g.on_origin(*_origin_e7(10.0, 10.0))
    g.on_ground_height(5.9, 5.0, armed=True)  # a bridge (re)started in flight takes the first pair
    assert g.known
    assert g.offset_enu_m[2] == pytest.approx(-0.9)


def test_far_or_null_origins_are_refused_and_a_moved_origin_is_followed() -> None:
    f = VehicleFrame(FIELD)
    assert "not a position" in (f.on_origin(0, 0) or "")
    assert f.needs_origin
    far = f.on_origin(*_origin_e7(8000.0, 0.0))
    assert far is not None
    assert "will not fly" in far
    assert far.level == logging.ERROR
    assert f.needs_origin
    f.on_origin(*_origin_e7(20.0, 0.0))
    assert f.on_origin(*_origin_e7(20.0, 0.0)) is None, "the same origin again says nothing"
    moved = f.on_origin(*_origin_e7(25.0, 0.0))
    assert moved is not None
    assert "moved" in moved
    assert moved.level == logging.WARNING, "an origin that moves under a flying fleet is worth a warning"
    assert f.offset_enu_m[0] == pytest.approx(25.0, abs=0.015)


def test_setpoints_are_sent_in_the_vehicle_frame() -> None:
    from agri_common.types import ReferencePoint

    ref = ReferencePoint(np.array([100.0, 50.0, 4.0]), np.array([5.0, 0.0, 0.0]))
    offset = np.array([30.0, -20.0, 0.5])
    sp = position_target(ref, offset)
    assert np.allclose(sp.position_ned_m, [70.0, 70.0, -3.5])  # NED of (70, 70, 3.5)
    assert np.allclose(sp.velocity_ned_mps, [0.0, 5.0, 0.0]), "velocities do not move"
    hold = hold_target(np.array([100.0, 50.0, 4.0]), 0.0, offset)
    assert np.allclose(hold.position_ned_m, sp.position_ned_m)
    assert np.allclose(position_target(ref).position_ned_m, [50.0, 100.0, -4.0])


@pytest.mark.parametrize(("lat", "lon", "needle"), [
    (34.0, math.nan, "together"), (math.nan, 113.0, "together"), (95.0, 113.0, "WGS84"), (34.0, 200.0, "WGS84"),
])
def test_bad_field_origins_are_rejected(lat: float, lon: float, needle: str) -> None:
    with pytest.raises(BridgeConfigError, match=needle):
        BridgeConfig(field_origin_lat_deg=lat, field_origin_lon_deg=lon)


def test_field_origin_property() -> None:
    assert BridgeConfig().field_origin is None
    o = BridgeConfig(field_origin_lat_deg=34.75, field_origin_lon_deg=113.62).field_origin
    assert o is not None
    assert (o.lat_deg, o.lon_deg) == (34.75, 113.62)


class _Msg:
    def __init__(self, kind: str, **fields: float) -> None:
        self._kind = kind
        self.__dict__.update(fields)

    def get_type(self) -> str:
        return self._kind

    def get_srcSystem(self) -> int:
        return 1


def test_vertical_offset_pairs_the_two_messages_at_one_instant() -> None:
    """Climbing at 1 m/s, a height above home 20 ms after the local position: the local up is carried to that
    instant, so the offset is the true 0, not the 2 cm of climb between the two messages."""
    from agri_mavlink_bridge.config import Autopilot
    from agri_mavlink_bridge.telemetry import TelemetryTracker

    t = TelemetryTracker(Autopilot.ARDUPILOT, target_system=1, frame=VehicleFrame(FIELD))
    lat, lon = _origin_e7(0.0, 0.0)
    t.update(_Msg("GPS_GLOBAL_ORIGIN", latitude=lat, longitude=lon, altitude=0), 0.0)
    t.update(_Msg("LOCAL_POSITION_NED", time_boot_ms=1000, x=0.0, y=0.0, z=-1.0, vx=0.0, vy=0.0, vz=-1.0), 1.0)
    assert not t.frame.known
    t.update(_Msg("GLOBAL_POSITION_INT", time_boot_ms=1020, relative_alt=1020, lat=0, lon=0, alt=0, vx=0, vy=0,
                  vz=0, hdg=0), 1.02)
    assert t.frame.known
    assert t.frame.offset_enu_m[2] == pytest.approx(0.0, abs=1e-9)
    u = TelemetryTracker(Autopilot.ARDUPILOT, target_system=1, frame=VehicleFrame(FIELD))
    u.update(_Msg("GPS_GLOBAL_ORIGIN", latitude=lat, longitude=lon, altitude=0), 0.0)
    u.update(_Msg("LOCAL_POSITION_NED", time_boot_ms=1000, x=0.0, y=0.0, z=-1.0, vx=0.0, vy=0.0, vz=0.0), 1.0)
    u.update(_Msg("GLOBAL_POSITION_INT", time_boot_ms=1500, relative_alt=1500, lat=0, lon=0, alt=0, vx=0, vy=0,
                  vz=0, hdg=0), 1.5)
    assert not u.frame.known, "half a second apart: not one state, not paired"
    assert not u.snapshot().have_position

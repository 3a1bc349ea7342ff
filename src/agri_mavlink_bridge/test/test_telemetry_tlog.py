"""The reference ArduCopter tlog decoded as the telemetry the bridge would receive."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pymavlink import mavutil

from agri_mavlink_bridge.config import Autopilot
from agri_mavlink_bridge.frames import enu_to_ned
from agri_mavlink_bridge.setpoints import (
    ATTITUDE_MASK_IGNORE_BODY_RATES,
    MASK_POSITION_ONLY,
    MASK_VELOCITY_ONLY,
)
from agri_mavlink_bridge.telemetry import TelemetryTracker, VehicleSnapshot

REF = Path(__file__).resolve().parents[4] / "shared" / "reference"
TLOG = REF / "arducopter-guided.tlog"
pytestmark = pytest.mark.skipif(not TLOG.exists(), reason=f"reference tlog not found at {TLOG}")


def _messages() -> list[tuple[float, Any]]:
    conn = mavutil.mavlink_connection(str(TLOG), dialect="ardupilotmega")
    out: list[tuple[float, Any]] = []
    t0 = None
    while (msg := conn.recv_match()) is not None:
        t0 = msg._timestamp if t0 is None else t0
        out.append((msg._timestamp - t0, msg))
    return out


@pytest.fixture(scope="module")
def replay() -> dict[str, VehicleSnapshot]:
    """Snapshots of the tracker at the end of every phase of the recording."""
    phases = json.loads((REF / "arducopter-guided-phases.json").read_text())["phases"]
    tracker = TelemetryTracker(Autopilot.ARDUPILOT, target_system=1)
    snaps: dict[str, VehicleSnapshot] = {}
    msgs = _messages()
    k = 0
    marks = sorted([(ph["t_end"], ph["phase"]) for ph in phases] + [(73.5, "attitude_control")])
    for t_end, name in marks:
        while k < len(msgs) and msgs[k][0] < t_end:
            tracker.update(msgs[k][1], msgs[k][0])
            k += 1
        snaps[name] = tracker.snapshot()
    snaps["counters"] = tracker.counters  # type: ignore[assignment]
    return snaps


def test_every_vehicle_telemetry_message_is_used_and_gcs_ones_are_not(replay: dict[str, Any]) -> None:
    c = replay["counters"]
    # tlog md: ATTITUDE 1892 + LOCAL_POSITION_NED 1112 + GLOBAL_POSITION_INT 946 + SYS_STATUS 189
    # + BATTERY_STATUS 189 + HEARTBEAT 103 + GPS_GLOBAL_ORIGIN 2 from the vehicle
    assert c.accepted == 1892 + 1112 + 946 + 189 + 189 + 103 + 2
    assert c.wrong_system == 97  # the GCS's own HEARTBEATs (system 255)


def test_modes_and_arming_through_the_flight(replay: dict[str, VehicleSnapshot]) -> None:
    assert replay["1_connect"].mode == "STABILIZE"
    assert replay["1_connect"].system_status == 1
    s = replay["3_guided_and_arm"]
    assert s.mode == "GUIDED"
    assert s.armed
    assert s.base_mode == 0xD9
    assert replay["2_arm_too_early"].armed is False
    assert replay["9_land"].mode == "LAND"
    assert not replay["9_land"].armed
    assert replay["9_land"].base_mode == 0x59
    assert not replay["3_guided_and_arm"].have_position or replay["3_guided_and_arm"].position_time_s > 41.0


def test_position_target_leg_ends_at_enu_20m_north(replay: dict[str, VehicleSnapshot]) -> None:
    s = replay["5_position_target"]
    # GCS sent NED (20, 0, -5): 20 m north, 5 m up -> ENU (0, 20, 5)
    assert np.allclose(s.position_m, [0.0, 20.0, 5.0], atol=0.3)
    assert np.linalg.norm(s.velocity_mps) < 0.2
    assert s.relative_alt_m == pytest.approx(5.0, abs=0.2)
    state = s.to_state(mass_kg=40.0, spraying=False, holding=False)
    assert not state.landed


def test_velocity_leg_moves_north_then_holds(replay: dict[str, VehicleSnapshot]) -> None:
    s = replay["6_velocity_target"]
    assert s.position_m[1] == pytest.approx(35.98, abs=0.3)
    assert abs(s.velocity_mps[1]) < 0.1


def test_attitude_leg_reads_as_enu_pitch(replay: dict[str, VehicleSnapshot]) -> None:
    # SET_ATTITUDE_TARGET asked NED/FRD pitch -5 deg (nose down, flying north) = ENU/FLU pitch +5 deg
    s = replay["attitude_control"]
    assert math.degrees(s.attitude_rad[1]) == pytest.approx(5.0, abs=0.1)
    assert math.degrees(s.attitude_rad[2]) == pytest.approx(90.0, abs=1.0)  # NED yaw ~0 = facing north
    assert s.velocity_mps[1] > 0.5
    assert s.base_mode == 0xD1


def test_gcs_setpoints_of_the_tlog_use_our_masks() -> None:
    masks_pos, masks_att = set(), set()
    for _, msg in _messages():
        if msg.get_type() == "SET_POSITION_TARGET_LOCAL_NED":
            masks_pos.add(msg.type_mask)
        elif msg.get_type() == "SET_ATTITUDE_TARGET":
            masks_att.add(msg.type_mask)
    assert masks_pos == {MASK_POSITION_ONLY, MASK_VELOCITY_ONLY}
    assert masks_att == {ATTITUDE_MASK_IGNORE_BODY_RATES}
    assert np.allclose(enu_to_ned(np.array([0.0, 20.0, 5.0])), [20.0, 0.0, -5.0])


def test_the_recorded_vehicle_is_placed_by_its_gps_global_origin() -> None:
    """ArduCopter sent GPS_GLOBAL_ORIGIN at origin set (19.87 s) and at arming: a field frame whose origin is
    100 m west and 50 m south of it sees the whole flight 100 m east and 50 m north, and no position before."""
    from agri_common.field import GeoOrigin
    from agri_common.geojson import enu_to_lla
    from agri_mavlink_bridge.vehicle_frame import VehicleFrame

    msgs = _messages()
    first = next(m for _t, m in msgs if m.get_type() == "GPS_GLOBAL_ORIGIN")
    ekf = GeoOrigin(first.latitude * 1e-7, first.longitude * 1e-7)
    lon, lat = enu_to_lla(np.array([[-100.0, -50.0]]), ekf)[0]
    plain = TelemetryTracker(Autopilot.ARDUPILOT, target_system=1)
    placed = TelemetryTracker(Autopilot.ARDUPILOT, target_system=1, frame=VehicleFrame(GeoOrigin(lat, lon)))
    seen_before_origin = False
    for t, msg in msgs:
        plain.update(msg, t)
        placed.update(msg, t)
        if plain.snapshot().have_position and not placed.frame.known:
            seen_before_origin |= placed.snapshot().have_position
    assert not seen_before_origin
    a, b = plain.snapshot(), placed.snapshot()
    assert b.have_position
    assert b.position_m - a.position_m == pytest.approx([100.0, 50.0, 0.0], abs=0.02)
    assert placed.frame_events
    assert "set" in placed.frame_events[0]

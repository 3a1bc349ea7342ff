"""A bridge uploads a geofence to the simulated ArduCopter, which keeps it and takes FENCE_ACTION (RTL) on a breach.

Co-simulation on one fake clock, real MAVLink framing over loopback UDP (the mission protocol's
MISSION_COUNT / MISSION_REQUEST_INT / MISSION_ITEM_INT / MISSION_ACK, then MAV_CMD_DO_FENCE_ENABLE).
"""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import Polygon

from agri_common.field import Field, GeoOrigin, Obstacle
from agri_common.trajectory import Trajectory
from agri_common.types import ControlCommand, Phase
from agri_mavlink_bridge.autostart import Stage
from agri_mavlink_bridge.config import BridgeConfig
from agri_mavlink_bridge.fence import fence_for
from agri_sim.mavlink_vehicle_autopilot import RTL
from agri_sim.mavlink_vehicle_cosim import one_vehicle
from agri_sim.mavlink_vehicle_streams import GeoHome

pytestmark = pytest.mark.slow
HOME = (5.0, -10.0, 0.0)


def _east_leg(dt_s: float = 0.05) -> Trajectory:
    """Take off to 5 m in 5 s, 20 m east at up to 2 m/s, hover, land."""
    t = np.arange(0.0, 30.0 + 1e-9, dt_s)
    x = np.clip((t - 5.0) * 2.0, 0.0, 20.0)
    v = np.where((t > 5.0) & (t < 15.0), 2.0, 0.0)
    z = np.where(t < 5.0, 5.0 * np.clip(t / 5.0, 0, 1), np.where(t > 20.0, np.maximum(5.0 - 0.5 * (t - 20.0), 0), 5.0))
    phase = np.where(t < 5.0, int(Phase.TAKEOFF), np.where(t > 20.0, int(Phase.LANDING), int(Phase.TRANSIT)))
    n = t.size
    pos = np.column_stack([HOME[0] + x, np.full(n, HOME[1]), z])
    vel = np.column_stack([v, np.zeros(n), np.zeros(n)])
    return Trajectory(t, pos, vel, np.zeros((n, 3)), np.zeros(n), np.zeros(n), np.zeros(n, dtype=bool),
                      phase.astype(np.uint8), drone_id=0)


def _field(pole_x_m: float) -> Field:
    h = GeoHome()
    return Field(boundary=Polygon([(-10, -20), (60, -20), (60, 40), (-10, 40)]),
                 obstacles=(Obstacle("pole", (pole_x_m, HOME[1]), 1.0),), origin=GeoOrigin(h.lat_deg, h.lon_deg))


def _fly(fence_field: Field, fence_track: np.ndarray) -> tuple[object, list[str], Stage]:
    ref = _east_leg()
    origin = fence_field.origin
    assert origin is not None
    co, bridge = one_vehicle(HOME, BridgeConfig(auto_start=True))
    ap = co.server.autopilots[0]
    texts: list[str] = []
    send = ap.send

    def spy(msg: object) -> None:
        if getattr(msg, "get_type", lambda: "")() == "STATUSTEXT":
            texts.append(str(msg.text))  # type: ignore[attr-defined]
        send(msg)

    ap.send = spy  # type: ignore[method-assign]
    try:
        co.advance(2.5)  # quick boot: HEARTBEAT, origin set
        result = bridge.upload_fence(fence_for(fence_field, origin, fence_track).items)
        assert result.success, result.message
        assert ap.fence.enabled
        assert ap.fence.polygon is not None
        assert len(ap.fence.circles) == 1
        assert ap.fence.circles[0][0:2] == pytest.approx([fence_field.obstacles[0].center_m[0], HOME[1]], abs=0.05)
        assert bridge.autostart is not None
        bridge.on_reference(ref)
        z = np.zeros(3)
        co.feed[0] = lambda: bridge.on_command(ControlCommand(z, 392.0, z, z))
        while bridge.autostart.stage is not Stage.DONE and co.t < ref.duration_s + 40.0 and ap.mode != RTL:
            co.advance(0.1)
        stage = bridge.autostart.stage
    finally:
        co.close()
    return ap, texts, stage


def test_a_fence_that_clears_the_plan_lets_the_drone_fly_it() -> None:
    ref_xy = _east_leg().position_m
    ap, texts, stage = _fly(_field(pole_x_m=40.0), ref_xy)  # the pole is 15 m past the leg's end
    assert stage is Stage.DONE
    assert ap.fence.breaches == 0  # type: ignore[attr-defined]
    assert "Fence Breach" not in texts


def test_a_drone_flying_into_an_exclusion_circle_is_sent_home_by_its_autopilot() -> None:
    """The fence was made for another plan (home only); the flown leg crosses the pole's circle 10 m east."""
    ap, texts, stage = _fly(_field(pole_x_m=HOME[0] + 10.0), np.array([[HOME[0], HOME[1]]]))
    assert ap.mode == RTL  # type: ignore[attr-defined]
    assert ap.fence.breaches == 1  # type: ignore[attr-defined]
    assert "Fence Breach" in texts
    assert stage is not Stage.DONE


def test_a_bridge_that_requires_a_fence_takes_off_only_once_the_vehicle_holds_it() -> None:
    ref = _east_leg()
    fld = _field(pole_x_m=40.0)
    assert fld.origin is not None
    co, bridge = one_vehicle(HOME, BridgeConfig(auto_start=True, require_fence=True))
    ap = co.server.autopilots[0]
    assert bridge.autostart is not None
    try:
        bridge.on_reference(ref)
        z = np.zeros(3)
        co.feed[0] = lambda: bridge.on_command(ControlCommand(z, 392.0, z, z))
        co.advance(8.0)  # booted, position known: it would have armed by now
        assert bridge.autostart.stage is Stage.WAIT
        assert not ap.armed
        assert bridge.counters.setpoints_sent == 0
        bridge.set_fence(fence_for(fld, fld.origin, ref.position_m).items)
        co.advance(6.0)
        assert bridge.fence_ready
        assert ap.fence.enabled, "enabled after the upload without a blocking call"
        assert ap.armed
        assert bridge.autostart.stage is not Stage.WAIT
        bridge.set_fence(None)  # a reference without its fence: nothing more is streamed
        sent = bridge.counters.setpoints_sent
        co.advance(1.0)
        assert bridge.counters.setpoints_sent == sent
    finally:
        co.close()


def test_a_fence_whose_enable_the_vehicle_refuses_is_not_held() -> None:
    """The upload is ACKed but DO_FENCE_ENABLE is refused: the vehicle does not enforce the fence, so a
    bridge that requires one flies nothing; once the vehicle accepts the enable (it is retried), it flies."""
    ref = _east_leg()
    fld = _field(pole_x_m=40.0)
    assert fld.origin is not None
    co, bridge = one_vehicle(HOME, BridgeConfig(auto_start=True, require_fence=True))
    ap = co.server.autopilots[0]
    assert bridge.autostart is not None
    try:
        ap.fence.refuse_enable = True
        bridge.on_reference(ref)
        z = np.zeros(3)
        co.feed[0] = lambda: bridge.on_command(ControlCommand(z, 392.0, z, z))
        bridge.set_fence(fence_for(fld, fld.origin, ref.position_m).items)
        co.advance(8.0)
        assert bridge.fence_upload is not None
        assert bridge.fence_upload.state.name == "DONE", "the upload itself went through"
        assert not ap.fence.enabled
        assert not bridge.fence_ready
        assert not ap.armed
        assert bridge.counters.setpoints_sent == 0
        assert bridge.counters.nacks >= 1
        ap.fence.refuse_enable = False
        co.advance(8.0)  # the enable is retried
        assert ap.fence.enabled
        assert bridge.fence_ready
        assert ap.armed
    finally:
        co.close()

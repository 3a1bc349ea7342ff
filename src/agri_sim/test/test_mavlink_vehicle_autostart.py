"""A bridge with ``auto_start`` flies a whole (short) mission on its own against a simulated ArduCopter.

Co-simulation on one fake clock (:class:`agri_sim.mavlink_vehicle_cosim.CoSim`): the bridge
switches to GUIDED, arms (refused until the quick boot's EKF has a position), takes off with
NAV_TAKEOFF, streams the reference only once the take-off is done, and lands at its LANDING phase.
"""

from __future__ import annotations

import numpy as np
import pytest

from agri_common.trajectory import Trajectory
from agri_common.types import ControlCommand, Phase
from agri_mavlink_bridge.autostart import Stage, takeoff_plan
from agri_mavlink_bridge.config import BridgeConfig
from agri_mavlink_bridge.setpoints import PositionTarget
from agri_sim.mavlink_vehicle_cosim import one_vehicle
from agri_sim.mavlink_vehicle_streams import GeoHome

pytestmark = pytest.mark.slow


def _short_mission(home: tuple[float, float, float] = (5.0, -10.0, 0.0), dt_s: float = 0.05) -> Trajectory:
    """Take off to 5 m in 5 s, 20 m east (1 m/s^2 up to 4 m/s and down), hover 2 s, land at 0.5 m/s."""
    t = np.arange(0.0, 5.0 + 24.0 + 2.0 + 10.0 + 1e-9, dt_s)
    x, v, a = np.zeros_like(t), np.zeros_like(t), np.zeros_like(t)
    z = np.zeros_like(t)
    phase = np.full(t.shape, int(Phase.TRANSIT), dtype=np.uint8)
    for k, tk in enumerate(t):
        if tk < 5.0:
            u = tk / 5.0
            z[k], phase[k] = 5.0 * u * u * (3.0 - 2.0 * u), int(Phase.TAKEOFF)
            continue
        tau = tk - 5.0  # trapezoid: 4 s at +1 m/s^2, 1 s at 4 m/s, 4 s at -1 m/s^2 (8 + 4 + 8 = 20 m)
        if tau < 4.0:
            x[k], v[k], a[k] = 0.5 * tau * tau, tau, 1.0
        elif tau < 5.0:
            x[k], v[k] = 8.0 + 4.0 * (tau - 4.0), 4.0
        elif tau < 9.0:
            d = tau - 5.0
            x[k], v[k], a[k] = 12.0 + 4.0 * d - 0.5 * d * d, 4.0 - d, -1.0
        else:
            x[k] = 20.0
        z[k] = 5.0
        if tau >= 11.0:
            z[k], phase[k] = max(5.0 - 0.5 * (tau - 11.0), 0.0), int(Phase.LANDING)
    n = t.size
    pos = np.column_stack([home[0] + x, np.full(n, home[1]), home[2] + z])
    vel = np.column_stack([v, np.zeros(n), np.zeros(n)])
    acc = np.column_stack([a, np.zeros(n), np.zeros(n)])
    return Trajectory(t, pos, vel, acc, np.zeros(n), np.zeros(n), np.zeros(n, dtype=bool), phase, drone_id=0)


def test_auto_start_takes_off_flies_the_reference_and_lands() -> None:
    ref = _short_mission()
    t_first, height = takeoff_plan(ref)
    home = tuple(float(v) for v in ref.position_m[0])
    co, bridge = one_vehicle(home)  # type: ignore[arg-type]
    server = co.server
    assert bridge.autostart is not None
    sent: list[tuple[float, Stage, PositionTarget]] = []
    bridge.on_setpoint = lambda sp: sent.append((co.t, bridge.autostart.stage, sp))  # type: ignore[union-attr]
    stages: list[Stage] = [Stage.WAIT]
    go = bridge.autostart._go
    bridge.autostart._go = lambda stage: (stages.append(stage), go(stage))[1]  # type: ignore[method-assign]
    heights: list[float] = []
    errors: list[float] = []
    try:
        bridge.on_reference(ref)
        z = np.zeros(3)
        co.feed[0] = lambda: bridge.on_command(ControlCommand(z, 392.0, z, z))
        while bridge.autostart.stage is not Stage.DONE and co.t < ref.duration_s + 60.0:
            co.advance(0.1)
            s = server.sim.states()[0]
            heights.append(float(s.position_m[2] - home[2]))
            if bridge.autostart.stage is Stage.FLYING:
                errors.append(float(np.linalg.norm(s.position_m - ref.sample(co.t - bridge.autostart.flight_start_s)
                                                   .position_m)))
        final_xy = server.sim.states()[0].position_m[0:2].copy()
    finally:
        co.close()
    assert stages[-1] is Stage.DONE
    assert stages == [Stage.WAIT, Stage.GUIDED, Stage.ARM, Stage.TAKEOFF, Stage.CLIMB, Stage.FLYING, Stage.LANDING,
                      Stage.DONE]
    assert max(heights) == pytest.approx(height, abs=0.5)
    assert heights[-1] < 0.2  # landed
    assert not server.autopilots[0].armed  # and disarmed
    assert sent  # no setpoint before the take-off was done
    assert all(stage in (Stage.FLYING, Stage.LANDING, Stage.DONE) for _t, stage, _sp in sent)
    assert max(errors) < 0.3  # it flew the reference (calm air; ArduCopter's default tuning)
    assert float(np.linalg.norm(final_xy - ref.position_m[-1, 0:2])) < 0.3  # and landed where it ends
    assert t_first > 0.0


def _fly(ref: Trajectory, bridge_config: BridgeConfig) -> tuple[float, float, float, float]:
    """Fly ``ref`` with a vehicle whose EKF origin is its home; (the largest error of the true position from the
    reference while flying it, of the bridge's reported position from the true one (with the telemetry's lag),
    the landing's miss, and the reported position's error once landed), m."""
    home = tuple(float(v) for v in ref.position_m[0])
    co, bridge = one_vehicle(home, bridge_config, ekf_origin_at_home=True)  # type: ignore[arg-type]
    assert bridge.autostart is not None
    flown, reported = [0.0], [0.0]
    try:
        bridge.on_reference(ref)
        z = np.zeros(3)
        co.feed[0] = lambda: bridge.on_command(ControlCommand(z, 392.0, z, z))
        while bridge.autostart.stage is not Stage.DONE and co.t < ref.duration_s + 60.0:
            co.advance(0.1)
            truth = co.server.sim.states()[0].position_m
            if bridge.snapshot().have_position:
                reported.append(float(np.linalg.norm(bridge.snapshot().position_m - truth)))
            if bridge.autostart.stage is Stage.FLYING:
                want = ref.sample(co.t - bridge.autostart.flight_start_s).position_m
                flown.append(float(np.linalg.norm(truth - want)))
        miss = float(np.linalg.norm(co.server.sim.states()[0].position_m[0:2] - ref.position_m[-1, 0:2]))
        co.advance(1.0)  # landed and still: the telemetry's lag no longer moves it
        still = float(np.linalg.norm(bridge.snapshot().position_m - co.server.sim.states()[0].position_m))
    finally:
        co.close()
    assert bridge.autostart.stage is Stage.DONE
    return max(flown), max(reported), miss, still


def test_field_origin_moves_positions_by_the_vehicles_own_ekf_origin() -> None:
    """A real vehicle's local frame starts where it booted. With the field origin set, the bridge reads the
    vehicle's GPS_GLOBAL_ORIGIN and flies the field-frame reference where it is; without, the whole flight
    is shifted by the home's offset from the field origin (here 40 m east, 25 m south)."""
    ref = _short_mission(home=(40.0, -25.0, 0.0))
    origin = GeoHome()  # the simulated vehicles' field origin
    placed = BridgeConfig(auto_start=True, field_origin_lat_deg=origin.lat_deg, field_origin_lon_deg=origin.lon_deg)
    flown, reported, miss, still = _fly(ref, placed)
    assert flown < 0.3
    assert reported < 0.1, "the reported position is the true one in the field frame, up to the telemetry's lag"
    assert still < 0.002, "and exactly so at rest (ArduPilot's origin is degE7, and GPS_GLOBAL_ORIGIN says it)"
    assert miss < 0.3
    _flown, reported_naive, miss_naive, _still = _fly(ref, BridgeConfig(auto_start=True))
    assert reported_naive > 40.0, "without the field origin the bridge reports the vehicle's local frame"
    assert miss_naive > 40.0, "and flies the reference from the vehicle's home: the whole mission misplaced"


@pytest.mark.parametrize("origin_north_m", [0.0, 6000.0])
def test_nothing_is_flown_before_the_vehicle_is_placed_on_the_field(origin_north_m: float) -> None:
    """An operator's bridge (no auto start, no fleet gate) with the vehicle in GUIDED and a reference:
    while the vehicle's EKF origin is not accepted (here 6 km from the field's: refused), its positions
    are in its own frame, so the bridge streams no setpoint and reports no position; with the origin
    accepted it streams at once."""
    ref = _short_mission()
    origin = GeoHome()
    config = BridgeConfig(auto_start=False, field_origin_lat_deg=origin.lat_deg + origin_north_m / 111_320.0,
                          field_origin_lon_deg=origin.lon_deg)
    co, bridge = one_vehicle(tuple(float(v) for v in ref.position_m[0]), config,  # type: ignore[arg-type]
                             ekf_origin_at_home=True)
    try:
        z = np.zeros(3)
        co.feed[0] = lambda: bridge.on_command(ControlCommand(z, 392.0, z, z))  # its controller
        co.advance(3.0)  # boot, streams, origin request
        assert bridge.set_mode("GUIDED").success
        bridge.on_reference(ref)
        co.advance(3.0)
        placed = bridge.snapshot().have_position
        sent = bridge.counters.setpoints_sent
    finally:
        co.close()
    assert bridge.snapshot().mode == "GUIDED"
    if origin_north_m:
        assert not placed
        assert sent == 0
    else:
        assert placed
        assert sent > 20


def test_a_lost_stream_stops_the_vehicle_at_its_target_as_the_timeout_left_it() -> None:
    """ArduCopter's position controller moves a position-velocity target along its velocity between
    updates (input_pos_vel_accel); GUID_TIMEOUT zeroes the velocity but keeps that moved target. So a
    drone cruising at 4 m/s whose stream stops comes to rest about v x GUID_TIMEOUT beyond the last
    target it received, not back at it."""
    from dataclasses import replace

    from agri_sim.mavlink_vehicle_server import LinkOutage

    t = np.arange(0.0, 40.0, 0.05)
    n = t.size
    x = np.where(t < 5.0, 0.0, 4.0 * (t - 5.0))
    z = np.where(t < 5.0, t, 5.0)
    phase = np.where(t < 5.0, int(Phase.TAKEOFF), int(Phase.TRANSIT)).astype(np.uint8)
    vel = np.column_stack([np.where(t < 5.0, 0.0, 4.0), np.zeros(n), np.where(t < 5.0, 1.0, 0.0)])
    ref = Trajectory(t, np.column_stack([x, np.zeros(n), z]), vel, np.zeros((n, 3)), np.zeros(n), np.zeros(n),
                     np.zeros(n, dtype=bool), phase, drone_id=0)
    co, bridge = one_vehicle((0.0, 0.0, 0.0), BridgeConfig(auto_start=True), sprayer_tune=True)  # GUID_TIMEOUT 0.5
    ap = co.server.autopilots[0]
    assert bridge.autostart is not None
    try:
        bridge.on_reference(ref)
        zero = np.zeros(3)
        co.feed[0] = lambda: bridge.on_command(ControlCommand(zero, 392.0, zero, zero))
        while bridge.autostart.stage is not Stage.FLYING and co.t < 60.0:
            co.advance(0.1)
        co.advance(8.0)  # cruising east at 4 m/s
        co.server.config = replace(co.server.config, link_outages=(
            LinkOutage(0, co.t - co.server.first_setpoint_s(0), 6.0),))
        co.advance(0.2)
        last = ap._target  # the last target the stream delivered
        timeout_s = ap.params["GUID_TIMEOUT"]
        co.advance(4.0)
        rest = co.server.sim.states()[0].position_m.copy()
        speed = float(np.linalg.norm(co.server.sim.states()[0].velocity_mps))
    finally:
        co.close()
    frozen = last.position_m + last.velocity_mps * timeout_s
    assert float(last.velocity_mps[0]) == pytest.approx(4.0, abs=0.3)
    assert speed < 0.3  # at rest
    assert abs(float(rest[0] - frozen[0])) < 0.5
    assert float(rest[0] - last.position_m[0]) > 1.5  # not snapped back to the last target received


def test_an_operators_bridge_streams_a_reference_only_from_on_it() -> None:
    """No auto start and no fleet gate: a reference whose current point is 20 m from the vehicle is not
    flown to in a straight line; the bridge holds the vehicle until it is within the rejoin radius. A
    reference that starts at the vehicle is streamed at once."""
    origin = GeoHome()
    config = BridgeConfig(auto_start=False, field_origin_lat_deg=origin.lat_deg, field_origin_lon_deg=origin.lon_deg)
    home = (5.0, -10.0, 0.0)
    results = []
    hover = ControlCommand(np.zeros(3), 392.0, np.zeros(3), np.zeros(3))
    for offset_m in (20.0, 0.0):
        ref = _short_mission(home=(home[0] + offset_m, home[1], 0.0))
        co, bridge = one_vehicle(home, config, ekf_origin_at_home=True)
        try:
            co.feed[0] = lambda b=bridge: b.on_command(hover)
            co.advance(3.0)
            assert bridge.set_mode("GUIDED").success
            bridge.on_reference(ref)
            streamed = []
            for _ in range(30):
                co.advance(0.1)
                streamed.append(bridge.flying_reference)
            results.append((any(streamed), bridge.counters.holds_sent, bridge.counters.setpoints_sent))
        finally:
            co.close()
    (far_streamed, far_holds, far_sent), (near_streamed, _near_holds, near_sent) = results
    assert not far_streamed
    assert far_sent > 0
    assert far_holds == far_sent  # only holds where it is
    assert near_streamed
    assert near_sent > 20

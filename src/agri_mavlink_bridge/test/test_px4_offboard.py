"""PX4's OFFBOARD entry: it takes the mode only with a setpoint stream already flowing (>= 2 Hz).

A minimal PX4-speaking vehicle over loopback UDP (real MAVLink 2 framing, pymavlink): HEARTBEAT with
MAV_AUTOPILOT_PX4 and its custom mode, LOCAL_POSITION_NED, ATTITUDE, GLOBAL_POSITION_INT. The bridge
waits for the fleet start (an operator's aircraft): before it, it streams a hold at the vehicle's
position, following the vehicle until it is in OFFBOARD and fixed from then on, and never the reference.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from pymavlink import mavutil

from agri_common.trajectory import Trajectory
from agri_common.types import ControlCommand, Phase
from agri_mavlink_bridge.bridge import Bridge
from agri_mavlink_bridge.config import BridgeConfig
from agri_mavlink_bridge.modes import px4_custom_mode
from agri_mavlink_bridge.setpoints import MASK_POSITION_VELOCITY_YAW
from agri_sim.mavlink_vehicle_cosim import free_udp_port

POSCTL, OFFBOARD = px4_custom_mode(3, 0), px4_custom_mode(6, 0)


class FakePx4:
    """Telemetry of a hovering PX4 vehicle at ``north_east_down_m``; records the setpoints it hears."""

    def __init__(self, port: int) -> None:
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=1, source_component=1,
                                               dialect="common")
        self.ned = np.array([3.0, -2.0, -5.0])
        self.custom_mode = POSCTL
        self.setpoints: list[tuple[float, object]] = []

    def pump(self, t_s: float) -> None:
        while (msg := self.conn.recv_match(blocking=False)) is not None:
            if msg.get_type() == "SET_POSITION_TARGET_LOCAL_NED":
                self.setpoints.append((t_s, msg))
        # (udpin sends nothing until the bridge's first datagram tells it where to)
        mav, boot_ms = self.conn.mav, int(t_s * 1000) & 0xFFFFFFFF
        mav.heartbeat_send(2, 12, 0x80 | 0x01 | 0x08, self.custom_mode, 4)  # armed, custom, guided; ACTIVE
        n, e, d = (float(v) for v in self.ned)
        mav.local_position_ned_send(boot_ms, n, e, d, 0.0, 0.0, 0.0)
        mav.attitude_send(boot_ms, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        mav.global_position_int_send(boot_ms, 0, 0, 0, int(-d * 1000), 0, 0, 0, 0)


def _reference() -> Trajectory:
    """A take-off then a leg far from the vehicle (40 m east): it must never be streamed here."""
    t = np.arange(0.0, 20.0, 0.05)
    n = t.size
    z = np.minimum(t, 5.0)
    pos = np.column_stack([40.0 + np.where(t > 5.0, t - 5.0, 0.0), np.zeros(n), z])
    phase = np.where(t < 5.0, int(Phase.TAKEOFF), int(Phase.SPRAY)).astype(np.uint8)
    return Trajectory(t, pos, np.zeros((n, 3)), np.zeros((n, 3)), np.zeros(n), np.zeros(n), np.zeros(n, dtype=bool),
                      phase, drone_id=0)


@pytest.mark.slow
def test_px4_gets_a_hold_stream_before_offboard_and_holds_where_it_switched() -> None:
    port = free_udp_port()
    vehicle = FakePx4(port)
    bridge = Bridge(BridgeConfig(connection_url=f"udpout:127.0.0.1:{port}", autopilot="px4",  # type: ignore[arg-type]
                                 guided_mode="OFFBOARD", wait_for_fleet_start=True))
    hover = ControlCommand(np.zeros(3), 392.0, np.zeros(3), np.zeros(3))
    try:
        bridge.on_reference(_reference())
        t0 = time.monotonic()

        def run(seconds: float) -> None:
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                vehicle.pump(time.monotonic() - t0)
                bridge.poll()
                bridge.on_command(hover)
                bridge.tick()
                time.sleep(0.02)

        run(2.0)  # in POSCTL: the hold follows the vehicle
        before = [m for _t, m in vehicle.setpoints]
        vehicle.ned = np.array([4.0, -2.0, -5.0])  # the operator moves it 1 m north
        run(1.0)
        moved = [m for t, m in vehicle.setpoints if t > 2.5]
        vehicle.custom_mode = OFFBOARD  # the operator switches: the stream was already flowing
        run(0.5)
        vehicle.ned = np.array([6.0, -2.0, -5.0])  # drifting 2 m in OFFBOARD
        n_before_drift = len(vehicle.setpoints)
        run(1.0)
        in_offboard = [m for _t, m in vehicle.setpoints[n_before_drift:]]
    finally:
        bridge.close()
        vehicle.conn.close()
    assert len(before) >= 2 * 2.0 * 0.5  # >= 2 Hz from the start (allowing the link's first second)
    for m in before + moved + in_offboard:
        assert m.type_mask == MASK_POSITION_VELOCITY_YAW  # holds only, never the reference 40 m away
        assert (m.vx, m.vy, m.vz) == (0.0, 0.0, 0.0)
    assert before[-1].x == pytest.approx(3.0, abs=1e-3)
    assert moved[-1].x == pytest.approx(4.0, abs=1e-3)  # following the vehicle before OFFBOARD
    assert all(m.x == pytest.approx(4.0, abs=1e-3) for m in in_offboard)  # fixed where it switched
    assert all(m.z == pytest.approx(-5.0, abs=1e-3) for m in before)
    assert bridge.counters.setpoints_sent == bridge.counters.holds_sent

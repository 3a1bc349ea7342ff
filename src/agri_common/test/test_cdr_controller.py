"""The controller-side CDR directions (FleetState in, FleetCommand out) against rclpy's serialization."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message

from agri_common.cdr import decode_fleet_state, encode_fleet_command
from agri_common.msg_convert import command_to_msg, duration_to_seconds, state_from_msg
from agri_common.types import ControlCommand
from agri_msgs.msg import DroneState, FleetCommand, FleetState

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
frames = st.sampled_from(["", "map", "base_link", "odom_frame_x"])
modes = st.sampled_from(["SIM", "HOLD", "LANDED", "", "OFFBOARD", "GUIDED_NOGPS"])


@st.composite
def drone_states(draw: st.DrawFn) -> DroneState:
    m = DroneState(drone_id=draw(st.integers(0, 2**32 - 1)), step=draw(st.integers(0, 2**64 - 1)))
    m.header.stamp.sec = draw(st.integers(0, 2**31 - 1))
    m.header.stamp.nanosec = draw(st.integers(0, 999_999_999))
    m.header.frame_id = draw(frames)
    v = draw(st.lists(finite, min_size=12, max_size=12))
    m.position.x, m.position.y, m.position.z = v[0:3]
    m.velocity.x, m.velocity.y, m.velocity.z = v[3:6]
    m.attitude.x, m.attitude.y, m.attitude.z = v[6:9]
    m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = v[9:12]
    m.mass_kg = draw(st.floats(1e-3, 1e3))
    m.tank_l = draw(finite)
    m.mode = draw(modes)
    m.spraying, m.armed, m.link_ok, m.healthy, m.holding, m.landed = draw(
        st.lists(st.booleans(), min_size=6, max_size=6))
    return m


@settings(max_examples=80, deadline=None)
@given(drones=st.lists(drone_states(), min_size=0, max_size=7), step=st.integers(0, 2**64 - 1), frame=frames)
def test_fleet_state_decodes_like_rclpy(drones: list[DroneState], step: int, frame: str) -> None:
    fleet = FleetState(step=step, drones=drones)
    fleet.header.frame_id = frame
    data = serialize_message(fleet)
    got_step, recs = decode_fleet_state(data)
    assert got_step == step
    back = deserialize_message(data, FleetState)
    assert len(recs) == len(back.drones)
    for rec, msg in zip(recs, back.drones, strict=True):
        want = state_from_msg(msg)
        assert (rec.drone_id, rec.step, rec.sec, rec.nanosec) == (
            msg.drone_id, msg.step, msg.header.stamp.sec, msg.header.stamp.nanosec)
        assert rec.t_s == duration_to_seconds(msg.header.stamp)
        for name in ("position_m", "velocity_mps", "attitude_rad", "body_rate_radps"):
            np.testing.assert_array_equal(getattr(rec.state, name), getattr(want, name))
        assert (rec.state.mass_kg, rec.state.tank_l, rec.state.spraying, rec.state.landed, rec.state.holding) == (
            want.mass_kg, want.tank_l, want.spraying, want.landed, want.holding)


vec = st.lists(finite, min_size=3, max_size=3).map(np.array)


@st.composite
def commands(draw: st.DrawFn) -> tuple[int, int, ControlCommand]:
    cmd = ControlCommand(thrust_world_n=draw(vec), collective_thrust_n=draw(finite), moment_body_nm=draw(vec),
                         attitude_setpoint_rad=draw(vec), spray=draw(st.booleans()), hold=draw(st.booleans()))
    return draw(st.integers(0, 2**32 - 1)), draw(st.integers(0, 2**64 - 1)), cmd


@settings(max_examples=80, deadline=None)
@given(cmds=st.lists(commands(), min_size=0, max_size=7), sec=st.integers(0, 2**31 - 1),
       nanosec=st.integers(0, 999_999_999), step=st.integers(0, 2**64 - 1))
def test_fleet_command_encodes_like_rclpy(cmds: list[tuple[int, int, ControlCommand]], sec: int, nanosec: int,
                                          step: int) -> None:
    """The bytes decode to the FleetCommand the executor-based container built (padding bytes may differ)."""
    want = FleetCommand(step=step)
    want.header.stamp.sec, want.header.stamp.nanosec, want.header.frame_id = sec, nanosec, "map"
    for drone_id, drone_step, cmd in cmds:
        c = command_to_msg(cmd, drone_id, drone_step)
        c.header = want.header
        want.commands.append(c)
    data = encode_fleet_command(sec, nanosec, step, cmds)
    ref = serialize_message(want)
    assert len(data) == len(ref)
    got = deserialize_message(data, FleetCommand)
    assert got == deserialize_message(ref, FleetCommand)
    assert [(c.drone_id, c.step, c.collective_thrust, c.spray, c.hold) for c in got.commands] == [
        (i, k, c.collective_thrust_n, c.spray, c.hold) for i, k, c in cmds]

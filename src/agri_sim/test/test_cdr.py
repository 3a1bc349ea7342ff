"""The hot-path CDR encoder/decoder against rclpy's own serialization."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message

from agri_common.cdr import (
    DroneStateRow,
    decode_drone_command,
    decode_fleet_command,
    encode_drone_state,
    encode_fleet_state,
)
from agri_msgs.msg import DroneCommand, DroneState, FleetCommand, FleetState

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
modes = st.sampled_from(["SIM", "HOLD", "LANDED", "", "OFFBOARD"])


@st.composite
def rows(draw: st.DrawFn, drone_id: int = 0) -> DroneStateRow:
    return DroneStateRow(drone_id=draw(st.integers(0, 2**32 - 1)), values=draw(st.lists(finite, min_size=14,
                         max_size=14)), spraying=draw(st.booleans()), armed=draw(st.booleans()), mode=draw(modes),
                         link_ok=draw(st.booleans()), healthy=draw(st.booleans()), holding=draw(st.booleans()),
                         landed=draw(st.booleans()))


def _check(msg: DroneState, row: DroneStateRow, sec: int, nanosec: int, step: int) -> None:
    assert msg.header.stamp.sec == sec
    assert msg.header.stamp.nanosec == nanosec
    assert msg.header.frame_id == "map"
    assert msg.drone_id == row.drone_id
    assert msg.step == step
    got = [msg.position.x, msg.position.y, msg.position.z, msg.velocity.x, msg.velocity.y, msg.velocity.z,
           msg.attitude.x, msg.attitude.y, msg.attitude.z, msg.angular_velocity.x, msg.angular_velocity.y,
           msg.angular_velocity.z, msg.mass_kg, msg.tank_l]
    assert got == list(row.values)
    assert (msg.spraying, msg.armed, msg.mode, msg.link_ok, msg.healthy, msg.holding, msg.landed) == (
        row.spraying, row.armed, row.mode, row.link_ok, row.healthy, row.holding, row.landed)


@settings(max_examples=60, deadline=None)
@given(row=rows(), sec=st.integers(0, 2**31 - 1), nanosec=st.integers(0, 999_999_999), step=st.integers(0, 2**64 - 1))
def test_drone_state_decodes_with_rclpy(row: DroneStateRow, sec: int, nanosec: int, step: int) -> None:
    data = encode_drone_state(sec, nanosec, step, row)
    msg = deserialize_message(data, DroneState)
    _check(msg, row, sec, nanosec, step)
    assert len(data) == len(serialize_message(msg))


@settings(max_examples=60, deadline=None)
@given(drones=st.lists(rows(), min_size=0, max_size=7), sec=st.integers(0, 2**31 - 1),
       nanosec=st.integers(0, 999_999_999), step=st.integers(0, 2**64 - 1))
def test_fleet_state_decodes_with_rclpy(drones: list[DroneStateRow], sec: int, nanosec: int, step: int) -> None:
    data = encode_fleet_state(sec, nanosec, step, drones)
    msg = deserialize_message(data, FleetState)
    assert msg.step == step
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id) == (sec, nanosec, "map")
    assert len(msg.drones) == len(drones)
    for m, row in zip(msg.drones, drones, strict=True):
        _check(m, row, sec, nanosec, step)
    assert len(data) == len(serialize_message(msg))


def _command(i: int, step: int, vals: list[float], *, spray: bool, hold: bool, frame: str) -> DroneCommand:
    m = DroneCommand(drone_id=i, step=step, collective_thrust=vals[0], spray=spray, hold=hold)
    m.header.frame_id = frame
    m.thrust_world.x, m.thrust_world.y, m.thrust_world.z = vals[1:4]
    m.moment_body.x, m.moment_body.y, m.moment_body.z = vals[4:7]
    m.attitude_setpoint.x, m.attitude_setpoint.y, m.attitude_setpoint.z = vals[7:10]
    return m


frames = st.sampled_from(["", "map", "base_link", "x"])
any_float = st.floats(width=64)


@settings(max_examples=60, deadline=None)
@given(i=st.integers(0, 2**32 - 1), step=st.integers(0, 2**64 - 1), vals=st.lists(any_float, min_size=10,
       max_size=10), spray=st.booleans(), hold=st.booleans(), frame=frames)
def test_drone_command_decodes_like_rclpy(i: int, step: int, vals: list[float], *, spray: bool, hold: bool,
                                          frame: str) -> None:
    rec = decode_drone_command(serialize_message(_command(i, step, vals, spray=spray, hold=hold, frame=frame)))
    assert (rec.drone_id, rec.step, rec.spray, rec.hold) == (i, step, spray, hold)
    for got, want in zip((rec.collective_thrust_n, *rec.moment_body_nm), (vals[0], *vals[4:7]), strict=True):
        assert got == want or (math.isnan(got) and math.isnan(want))


@settings(max_examples=40, deadline=None)
@given(n=st.integers(0, 6), step=st.integers(0, 2**63), frames_=st.lists(frames, min_size=7, max_size=7),
       thrust=st.lists(finite, min_size=6, max_size=6))
def test_fleet_command_decodes_like_rclpy(n: int, step: int, frames_: list[str], thrust: list[float]) -> None:
    fleet = FleetCommand(step=step)
    fleet.header.frame_id = frames_[6]
    fleet.commands = [_command(i, step + i, [thrust[i], 0, 0, 0, 1.0 * i, -2.0, 3.0, 0, 0, 0], spray=i % 2 == 0,
                               hold=i % 3 == 0, frame=frames_[i]) for i in range(n)]
    got_step, recs = decode_fleet_command(serialize_message(fleet))
    assert got_step == step
    assert [(r.drone_id, r.step, r.collective_thrust_n, r.moment_body_nm, r.spray, r.hold) for r in recs] == [
        (i, step + i, thrust[i], (1.0 * i, -2.0, 3.0), i % 2 == 0, i % 3 == 0) for i in range(n)]

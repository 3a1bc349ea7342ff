"""Reference trajectories from and to raw CDR (numpy structured view) against rclpy's serialization."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock as ClockMsg

from agri_common.cdr import (
    decode_header_stamp,
    decode_reference,
    decode_trajectory,
    decode_trajectory_ids,
    encode_clock,
    encode_trajectory,
)
from agri_common.errors import TrajectoryError
from agri_common.msg_convert import duration_to_seconds, seconds_to_time, trajectory_from_msg, trajectory_to_msg
from agri_common.trajectory import Trajectory
from agri_msgs.msg import Trajectory as TrajectoryMsg

finite = st.floats(-1e6, 1e6, allow_nan=False, width=64)
frames = st.sampled_from(["", "map", "base_link", "odom_frame_x"])


@st.composite
def trajectories(draw: st.DrawFn) -> Trajectory:
    n = draw(st.integers(1, 40))
    steps = draw(st.lists(st.floats(1e-3, 5.0), min_size=n, max_size=n))
    t = np.cumsum(steps) - steps[0] + draw(st.floats(0.0, 100.0))
    vals = np.array(draw(st.lists(finite, min_size=11 * n, max_size=11 * n))).reshape(n, 11)
    return Trajectory(
        t_s=t, position_m=vals[:, 0:3], velocity_mps=vals[:, 3:6], acceleration_mps2=vals[:, 6:9],
        yaw_rad=vals[:, 9], yaw_rate_radps=vals[:, 10],
        spray=np.array(draw(st.lists(st.booleans(), min_size=n, max_size=n))),
        phase=np.array(draw(st.lists(st.integers(0, 6), min_size=n, max_size=n)), dtype=np.uint8),
        drone_id=draw(st.integers(0, 2**32 - 1)), plan_id=draw(st.integers(0, 2**64 - 1)),
    )


def _assert_same(a: Trajectory, b: Trajectory) -> None:
    for name in ("t_s", "position_m", "velocity_mps", "acceleration_mps2", "yaw_rad", "yaw_rate_radps",
                 "spray", "phase"):
        got, want = getattr(a, name), getattr(b, name)
        assert got.dtype == want.dtype, name
        np.testing.assert_array_equal(got, want, err_msg=name)
    assert (a.drone_id, a.plan_id) == (b.drone_id, b.plan_id)


@settings(max_examples=60, deadline=None)
@given(traj=trajectories(), frame=frames, stamp_s=st.floats(0.0, 1e6))
def test_decode_equals_rclpy_deserialised_conversion(traj: Trajectory, frame: str, stamp_s: float) -> None:
    stamp = seconds_to_time(stamp_s)
    data = serialize_message(trajectory_to_msg(traj, stamp, frame))
    _assert_same(decode_trajectory(data), trajectory_from_msg(deserialize_message(data, TrajectoryMsg)))
    assert decode_header_stamp(data) == (stamp.sec, stamp.nanosec)
    assert decode_reference(data)[1] == duration_to_seconds(stamp)


@given(sec=st.integers(-(2**31), 2**31 - 1), nanosec=st.integers(0, 2**32 - 1))
def test_clock_deserialises_with_rclpy(sec: int, nanosec: int) -> None:
    back = deserialize_message(encode_clock(sec, nanosec), ClockMsg)
    assert (back.clock.sec, back.clock.nanosec) == (sec, nanosec)


@settings(max_examples=60, deadline=None)
@given(traj=trajectories(), frame=frames, stamp_s=st.floats(0.0, 1e6))
def test_encode_deserialises_like_the_rclpy_message(traj: Trajectory, frame: str, stamp_s: float) -> None:
    # (rclpy leaves its padding bytes uninitialised, so the bytes are compared through deserialisation)
    stamp = seconds_to_time(stamp_s)
    data = encode_trajectory(traj, stamp.sec, stamp.nanosec, frame)
    back = deserialize_message(data, TrajectoryMsg)
    want = trajectory_to_msg(traj, stamp, frame)
    assert (back.header.frame_id, back.header.stamp.sec, back.header.stamp.nanosec) == (
        frame, stamp.sec, stamp.nanosec)
    assert len(data) == len(serialize_message(want))
    _assert_same(trajectory_from_msg(back), trajectory_from_msg(want))
    _assert_same(decode_trajectory(data), trajectory_from_msg(want))


def test_refuses_bytes_that_are_not_a_trajectory() -> None:
    traj = Trajectory(t_s=np.array([0.0, 1.0]), position_m=np.zeros((2, 3)), velocity_mps=np.zeros((2, 3)),
                      acceleration_mps2=np.zeros((2, 3)), yaw_rad=np.zeros(2), yaw_rate_radps=np.zeros(2),
                      spray=np.zeros(2, dtype=np.bool_), phase=np.zeros(2, dtype=np.uint8))
    data = encode_trajectory(traj)
    with pytest.raises(TrajectoryError, match="does not fit"):
        decode_trajectory(data[:-40])
    with pytest.raises(TrajectoryError, match="not a little-endian CDR"):
        decode_trajectory(b"\x00\x00\x00\x00" + data[4:])
    with pytest.raises(TrajectoryError, match=r"truncated|not a little-endian"):
        decode_trajectory(data[:20])
    empty = serialize_message(TrajectoryMsg())
    with pytest.raises(TrajectoryError):
        decode_trajectory(empty)


def test_ids_of_a_malformed_trajectory_are_still_readable() -> None:
    """A leader whose time does not increase is refused, and still named by its plan."""
    msg = TrajectoryMsg(drone_id=3, plan_id=41)
    msg.points = [trajectory_to_msg(Trajectory(
        t_s=np.array([0.0, 1.0]), position_m=np.zeros((2, 3)), velocity_mps=np.zeros((2, 3)),
        acceleration_mps2=np.zeros((2, 3)), yaw_rad=np.zeros(2), yaw_rate_radps=np.zeros(2),
        spray=np.zeros(2, dtype=np.bool_), phase=np.zeros(2, dtype=np.uint8))).points[0]] * 2
    data = serialize_message(msg)
    with pytest.raises(TrajectoryError, match="strictly increase"):
        decode_trajectory(data)
    assert decode_trajectory_ids(data) == (3, 41)

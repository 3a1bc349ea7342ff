"""mission_node reads the lockstep step straight from the CDR bytes (bench round trip)."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import serialize_message

from agri_bringup.mission_node import cdr_step
from agri_msgs.msg import DroneCommand, DroneState, FleetCommand, FleetState


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**64 - 1), st.text(alphabet="abcdefghijklmnop_/", max_size=13), st.integers(0, 3))
def test_step_of_serialised_fleet_messages(step: int, frame_id: str, n: int) -> None:
    state = FleetState(step=step, drones=[DroneState(drone_id=i, step=step, mode="SIM") for i in range(n)])
    state.header.frame_id = frame_id
    state.header.stamp.sec, state.header.stamp.nanosec = 12, 345
    cmd = FleetCommand(step=step, commands=[DroneCommand(drone_id=i, step=step) for i in range(n)])
    cmd.header.frame_id = frame_id
    assert cdr_step(serialize_message(state)) == step
    assert cdr_step(serialize_message(cmd)) == step

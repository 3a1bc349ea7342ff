"""controller_container's raw hot path: bytes in, bytes out, the same lockstep answers as the message path."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import numpy as np
import pytest
import rclpy
from rclpy.serialization import deserialize_message, serialize_message

from agri_common.msg_convert import duration_to_seconds, state_from_msg, trajectory_to_msg
from agri_common.trajectory import Trajectory
from agri_common.types import Phase
from agri_msgs.msg import DroneState, FleetCommand, FleetState
from agri_smc_controller.container_node import ControllerContainer
from agri_smc_controller.runtime import ControllerRuntime


@pytest.fixture
def container() -> Iterator[ControllerContainer]:
    rclpy.init(args=["--ros-args", "-p", "drone_ids:=[0, 2]"])
    node = ControllerContainer()
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def fleet_state(step: int, ids: list[int]) -> FleetState:
    msg = FleetState(step=step)
    msg.header.stamp.sec, msg.header.stamp.nanosec = step // 100, (step % 100) * 10_000_000
    msg.header.frame_id = "map"
    for i in ids:
        d = DroneState(drone_id=i, step=step, mass_kg=25.0, mode="SIM")
        d.header = msg.header
        d.position.x, d.position.y, d.position.z = 1.0 * i, 0.1 * step, 4.9
        d.velocity.x = 0.01 * step
        d.attitude.z = 0.2
        msg.drones.append(d)
    return msg


def test_answers_like_the_message_path(container: ControllerContainer,
                                       hover_traj: Callable[..., Trajectory]) -> None:
    ids = [0, 1, 2]  # drone 1 belongs to another container
    assert container.answer(serialize_message(fleet_state(0, ids))) is None  # no reference yet
    traj = hover_traj((0.0, 0.0, 5.0), 10.0, Phase.SPRAY, spray=True)
    offline = {i: ControllerRuntime(i, container.params.settings.make_controller(),
                                    container.params.settings.runtime) for i in (0, 2)}
    for i in (0, 2):
        container._on_reference(i, serialize_message(trajectory_to_msg(traj)))  # references arrive raw
        offline[i].set_reference(traj, 0.0)
    for step in (0, 1, 2, 2, 3):
        state = fleet_state(step, ids)
        data = container.answer(serialize_message(state))
        assert data is not None
        out = deserialize_message(data, FleetCommand)
        assert (out.step, out.header.stamp, out.header.frame_id) == (step, state.header.stamp, "map")
        assert [c.drone_id for c in out.commands] == [0, 2]
        for c, d in zip(out.commands, [d for d in state.drones if d.drone_id != 1], strict=True):
            want = offline[c.drone_id].on_state(int(d.step), duration_to_seconds(d.header.stamp), state_from_msg(d))
            assert want is not None
            assert (c.step, c.spray, c.hold) == (step, want.spray, want.hold)
            assert c.collective_thrust == want.collective_thrust_n
            np.testing.assert_array_equal([c.moment_body.x, c.moment_body.y, c.moment_body.z], want.moment_body_nm)
            np.testing.assert_array_equal([c.thrust_world.x, c.thrust_world.y, c.thrust_world.z],
                                          want.thrust_world_n)


def test_rejects_truncated_bytes(container: ControllerContainer) -> None:
    data = serialize_message(fleet_state(0, [0]))
    assert container.answer(data[: len(data) // 2]) is None

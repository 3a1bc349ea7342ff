"""mission_node's start barrier (MAVLink backends): one /fleet/start once every drone is ready."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
import rclpy
from std_msgs.msg import Bool

from agri_bringup.mission_node import MissionNode


@pytest.fixture
def node() -> Iterator[MissionNode]:
    rclpy.init(args=["--ros-args", "-p", "n_drones:=3", "-p", "start_barrier:=true", "-p", "start_delay_s:=2.0",
                     "-p", "start_barrier_timeout_s:=30.0"])
    n = MissionNode()
    try:
        yield n
    finally:
        n.destroy_node()
        rclpy.try_shutdown()


def _capture(node: MissionNode) -> list[Any]:
    sent: list[Any] = []
    assert node._start_pub is not None
    node._start_pub.publish = sent.append  # type: ignore[method-assign]
    return sent


def test_the_fleet_starts_once_when_every_drone_is_ready(node: MissionNode) -> None:
    sent = _capture(node)
    node._on_ready(0, Bool(data=True))
    node._on_ready(1, Bool(data=False))  # not yet
    node._on_ready(2, Bool(data=True))
    assert sent == []
    now_ns = node.get_clock().now().nanoseconds
    node._on_ready(1, Bool(data=True))
    assert len(sent) == 1
    start_ns = sent[0].sec * 1_000_000_000 + sent[0].nanosec
    assert 1.9 < (start_ns - now_ns) * 1e-9 < 2.5  # start_delay_s after the last one
    node._on_ready(1, Bool(data=True))
    node._tick()
    assert len(sent) == 1  # once


def test_after_the_timeout_the_ready_drones_start(node: MissionNode) -> None:
    sent = _capture(node)
    node._on_ready(0, Bool(data=True))
    node._tick()
    assert sent == []
    node._ready[0] -= 31.0  # drone 0 has been ready for 31 s, drones 1 and 2 never were
    node._tick()
    assert len(sent) == 1


def test_without_the_barrier_nothing_is_published() -> None:
    rclpy.init(args=["--ros-args", "-p", "n_drones:=2"])
    try:
        n = MissionNode()
        try:
            assert n._start_pub is None
            n._on_ready(0, Bool(data=True))
            n._on_ready(1, Bool(data=True))
            assert not n._start_sent
        finally:
            n.destroy_node()
    finally:
        rclpy.try_shutdown()

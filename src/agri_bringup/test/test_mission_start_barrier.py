"""mission_node's start barrier (MAVLink backends): one /fleet/start once every drone is ready."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest
from std_msgs.msg import Bool

from agri_bringup.errors import MissionConfigError
from agri_bringup.mission_node import MissionNode
from agri_bringup.start_barrier import BarrierOpen, StartBarrier


@pytest.fixture
def node(mission_node: Callable[..., MissionNode]) -> MissionNode:
    return mission_node("n_drones:=3", "start_barrier:=true", "start_delay_s:=2.0", "start_barrier_timeout_s:=30.0")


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
    assert node.barrier is not None
    node.barrier.ready_since_s[0] -= 31.0  # drone 0 has been ready for 31 s, drones 1 and 2 never were
    node._tick()
    assert len(sent) == 1


def test_without_the_barrier_nothing_is_published(mission_node: Callable[..., MissionNode]) -> None:
    n = mission_node("n_drones:=2")
    assert n._start_pub is None
    n._on_ready(0, Bool(data=True))
    n._on_ready(1, Bool(data=True))
    assert n.barrier is None


def test_barrier_core_opens_once_when_all_are_ready_or_after_the_timeout() -> None:
    b = StartBarrier(3, timeout_s=30.0)
    assert b.check(0.0) is None  # nobody ready
    assert b.mark_ready(0, 0.0)
    assert not b.mark_ready(0, 5.0)  # the first report counts
    b.mark_ready(2, 1.0)
    assert b.check(29.9) is None  # drone 1 missing, 29.9 s < 30 s
    opened = b.check(30.0)
    assert opened == BarrierOpen(missing=(1,), waited_s=30.0)
    assert b.check(31.0) is None  # once
    all_in = StartBarrier(2, timeout_s=30.0)
    all_in.mark_ready(1, 3.0)
    all_in.mark_ready(0, 4.0)
    assert all_in.check(4.0) == BarrierOpen(missing=(), waited_s=1.0)


def test_barrier_core_refuses_a_bad_timeout() -> None:
    with pytest.raises(MissionConfigError, match="timeout"):
        StartBarrier(3, timeout_s=0.0)

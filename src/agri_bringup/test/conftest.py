"""Fixtures of the agri_bringup tests."""

from __future__ import annotations

from collections.abc import Callable, Iterator

import pytest
import rclpy

from agri_bringup.mission_node import MissionNode


@pytest.fixture
def mission_node() -> Iterator[Callable[..., MissionNode]]:
    """mission_node("name:=value", ...): one MissionNode in this process with those parameters
    (rclpy initialised for it; destroyed and shut down after the test)."""
    made: list[MissionNode] = []

    def make(*params: str) -> MissionNode:
        rclpy.init(args=["--ros-args", *[a for p in params for a in ("-p", p)]])
        made.append(MissionNode())
        return made[-1]

    try:
        yield make
    finally:
        for n in made:
            n.destroy_node()
        rclpy.try_shutdown()

"""Test helper (imported by path): write synthetic bags from ROS message objects
with the recorder's writer, and build messages of a synthetic mission."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
from rclpy.serialization import serialize_message

from agri_analysis.bag_writer import BagWriter, TopicInfo, make_qos
from agri_analysis.msgdefs import MessageDefinitions
from agri_common.msg_convert import seconds_to_time
from agri_msgs.msg import DroneState

LATCHED = ("/fleet/field", "/fleet/plan_info", "/fleet/leader_trajectory")
_DEFS: list[MessageDefinitions] = []


def msgtype_of(msg: Any) -> str:
    """``pkg/msg/Type`` of a generated message object."""
    mod = type(msg).__module__.split(".")[0]
    return f"{mod}/msg/{type(msg).__name__}"


def write_bag(path: Path, items: Iterable[tuple[str, Any, int]]) -> Path:
    """Write (topic, message, log_time_ns) items into a new closed bag at ``path``."""
    if not _DEFS:
        _DEFS.append(MessageDefinitions())
    defs = _DEFS[0]
    with BagWriter(path) as bag:
        for topic, msg, t_ns in items:
            if not bag.has_topic(topic):
                mt = msgtype_of(msg)
                text, rihs = defs.get(mt)
                latched = topic in LATCHED or topic.endswith("/reference")
                bag.add_topic(TopicInfo(topic, mt, (make_qos(True, latched, 1 if latched else 10),), text, rihs))
            bag.write(topic, serialize_message(msg), t_ns)
    return path


def state_msg(drone_id: int, step: int, t_s: float, xyz: Any, *, spraying: bool = False,
              landed: bool = False) -> DroneState:
    """A DroneState at sim time ``t_s``."""
    m = DroneState()
    m.header.stamp = seconds_to_time(t_s)
    m.header.frame_id = "map"
    m.drone_id = drone_id
    m.step = step
    p = np.asarray(xyz, dtype=float)
    m.position.x, m.position.y, m.position.z = float(p[0]), float(p[1]), float(p[2])
    m.mass_kg = 30.0
    m.spraying = spraying
    m.landed = landed
    return m

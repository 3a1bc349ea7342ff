"""Replay a bag like ``ros2 bag play``: serialized messages republished with their
recorded log-time spacing (divided by ``rate``), ``/clock`` included when it was
recorded. Each topic's publisher offers the recorded QoS (its first offered
profile: reliability and durability; latched topics keep their depth, volatile ones
get a deep history so that a lagging subscriber loses nothing), so latched topics
stay latched. Message types must be importable (the workspace sourced).
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import QosDurability, QosReliability

from agri_analysis.bag_io import NS_PER_S, BagReader
from agri_analysis.errors import BagError

MIN_DEPTH = 1000
"""History depth of volatile publishers: a subscriber that lags (a loaded machine) loses nothing."""
_SLEEP_SLICE_S = 0.05


def qos_from_offered(offered: Sequence[Any]) -> QoSProfile:
    """rclpy QoS from the first recorded offered profile (reliable volatile if none)."""
    if not offered:
        return QoSProfile(depth=MIN_DEPTH)
    q = offered[0]
    latched = q.durability == QosDurability.TRANSIENT_LOCAL
    return QoSProfile(
        depth=max(int(q.depth), 1 if latched else MIN_DEPTH),
        reliability=ReliabilityPolicy.BEST_EFFORT if q.reliability == QosReliability.BEST_EFFORT
        else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def _msg_class(msgtype: str) -> Any:
    pkg, _, name = msgtype.split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.msg"), name)
    except (ImportError, AttributeError) as exc:
        raise BagError(f"message type {msgtype} is not installed; source the workspace") from exc


def _sleep_until(deadline_s: float) -> bool:
    while rclpy.ok():
        left = deadline_s - time.monotonic()
        if left <= 0:
            return True
        time.sleep(min(left, _SLEEP_SLICE_S))
    return False


def play_bag(
    path: str | Path, rate: float = 1.0, topics: Sequence[str] | None = None, loop: bool = False,
    delay_s: float = 1.0,
) -> int:
    """Play ``path`` after ``delay_s`` (wall, lets subscribers discover the publishers);
    returns 0 at the end (or on Ctrl-C), raises BagError on bad input."""
    if not rate > 0 or not delay_s >= 0:
        raise BagError(f"rate must be > 0 and delay >= 0, got {rate} and {delay_s}")
    with BagReader(path) as bag:
        summary = bag.summary()
        chosen = [t for t in summary.topics if topics is None or t.name in topics]
        if topics is not None:
            missing = sorted(set(topics) - {t.name for t in chosen})
            if missing:
                raise BagError(f"{bag.path}: no topic(s) {', '.join(missing)} in the bag")
        classes = {t.name: _msg_class(t.msgtype) for t in chosen}
        rclpy.init()
        try:
            node = rclpy.create_node("bag_player")
            pubs = {t.name: node.create_publisher(classes[t.name], t.name, qos_from_offered(t.offered_qos))
                    for t in chosen}
            names = list(pubs)
            _sleep_until(time.monotonic() + delay_s)
            count = 0
            while rclpy.ok():
                first_ns: int | None = None
                wall0 = time.monotonic()
                for topic, _, log_ns, raw in bag.raw_messages(names):
                    if first_ns is None:
                        first_ns = log_ns
                    if not _sleep_until(wall0 + (log_ns - first_ns) / NS_PER_S / rate):
                        break
                    pubs[topic].publish(raw)
                    count += 1
                if not loop:
                    break
            node.get_logger().info(f"played {count} messages from {bag.path}")
            node.destroy_node()
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except RCLError:
            if rclpy.ok():
                raise  # a real failure; else a signal shut the context down under the executor: a normal stop
        finally:
            rclpy.try_shutdown()
    return 0

"""recorder_node: record every topic of the graph to a rosbag2 MCAP bag.

- Graph discovery every ``discovery_period_s`` (wall): each topic with at least one
  publisher gets a *raw* (serialized, never deserialised) subscription whose QoS
  matches its publishers: reliable when all of them are reliable, transient local
  when all of them are (the latched topics of ARCHITECTURE.md), else best effort /
  volatile. The publishers' QoS profiles are stored as the channel's
  ``offered_qos_profiles`` so replay can offer the same.
- Times: the log time of each message is this node's ROS clock. The fleet runs with
  ``use_sim_time: true``, so log times are mission (sim) time from ``/clock``
  (0 until the first ``/clock``); without a sim it is wall time. The receive wall
  time is stored as each message's MCAP ``publish_time``.
- Durability: the open chunk is flushed every ``flush_period_s`` (wall), so SIGKILL
  loses at most that much; SIGINT/SIGTERM close the bag completely (summary,
  ``metadata.yaml``). ``./agri bag repair`` recovers a killed bag.
- Throughput: after each executor turn (<= 50 ms) every message already queued on
  every subscription is taken and written (:meth:`RecorderNode.drain`). The executor
  alone takes one message per subscription per wait (~0.5 ms each here), which lost
  5 % of ``/fleet/state`` at ~400 lockstep steps/s on a loaded machine and 40-56 %
  at the composed layout's ~2000 steps/s.
"""

from __future__ import annotations

import importlib
import re
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from functools import partial
from pathlib import Path
from typing import Any

import rclpy
from rcl_interfaces.msg import ParameterDescriptor, ParameterType, SetParametersResult
from rclpy._rclpy_pybind11 import RCLError
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from agri_analysis.bag_writer import DEFAULT_FLUSH_PERIOD_S, BagWriter, TopicInfo, make_qos
from agri_analysis.errors import MessageDefinitionError, RecorderError
from agri_analysis.msgdefs import MessageDefinitions

SUBSCRIPTION_DEPTH = 1000
"""Queue depth of volatile subscriptions: bursts at 100 Hz x 5 drones never drop."""


def _desc(text: str, kind: int) -> ParameterDescriptor:
    return ParameterDescriptor(description=text, type=kind, read_only=True)


def _msg_class(msgtype: str) -> Any:
    pkg, _, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def _offered(endpoint_qos: QoSProfile) -> Any:
    reliable = endpoint_qos.reliability == ReliabilityPolicy.RELIABLE
    latched = endpoint_qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
    return make_qos(reliable, latched, max(int(endpoint_qos.depth), 1))


@dataclass(frozen=True)
class LocalTopic:
    """A topic whose messages the recorder's own process hands to :meth:`RecorderNode.record_local`
    (no DDS subscription): its type and the QoS its publisher offers."""

    topic: str
    msgtype: str
    reliable: bool = True
    latched: bool = False
    depth: int = 10


class RecorderNode(Node):
    """Subscribes to every topic (raw) and writes one MCAP bag.

    In-process use (``lockstep_fleet``): ``local_topics`` are written from
    :meth:`record_local` by the process that publishes them, at the log time it gives,
    and never subscribed; ``time_source`` (ns) replaces the node's clock as the log time
    of what arrives over DDS (the fleet's sim time, without a /clock callback per step).
    """

    def __init__(self, *, local_topics: tuple[LocalTopic, ...] = (), time_source: Callable[[], int] | None = None,
                 parameter_overrides: list[Parameter] | None = None) -> None:
        super().__init__("recorder", parameter_overrides=parameter_overrides)
        self._time_source = time_source
        dbl, st, i64 = ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_STRING, ParameterType.PARAMETER_INTEGER
        self.declare_parameter("bag_path", "", _desc("bag directory to create; '' = bags/agri_<UTC time>", st))
        self.declare_parameter(
            "flush_period_s", DEFAULT_FLUSH_PERIOD_S,
            _desc("max wall time data waits before reaching the file (s)", dbl),
        )
        self.declare_parameter("chunk_size_kib", 256, _desc("MCAP chunk size limit (KiB)", i64))
        self.declare_parameter("discovery_period_s", 0.5, _desc("graph discovery period, wall (s)", dbl))
        self.declare_parameter("exclude_regex", "", _desc("topics matching this regex are not recorded", st))
        self.declare_parameter(
            "fsync", False, _desc("fsync after each flush (survives power loss)", ParameterType.PARAMETER_BOOL)
        )
        self.add_on_set_parameters_callback(self._on_set)
        p = self.get_parameter
        flush_s = float(p("flush_period_s").value)
        disc_s = float(p("discovery_period_s").value)
        chunk_kib = int(p("chunk_size_kib").value)
        pattern = str(p("exclude_regex").value)
        if not (flush_s > 0 and disc_s > 0 and chunk_kib > 0):
            raise RecorderError("flush_period_s, discovery_period_s and chunk_size_kib must be > 0")
        try:
            self._exclude = re.compile(pattern) if pattern else None
        except re.error as exc:
            raise RecorderError(f"exclude_regex {pattern!r} is not a regular expression ({exc})") from exc
        path = str(p("bag_path").value) or f"bags/agri_{datetime.now(UTC).strftime('%Y%m%dT%H%M%SZ')}"
        self.defs = MessageDefinitions()
        self.bag = BagWriter(
            Path(path), chunk_size_b=chunk_kib * 1024, flush_period_s=flush_s, fsync=bool(p("fsync").value)
        ).open(time.monotonic())
        self._subs: dict[str, Any] = {}
        self._skipped: set[str] = set()
        self._local: set[str] = set()
        for lt in local_topics:
            self._add_local(lt)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(min(flush_s, 0.1), self._on_flush_timer, clock=steady)
        self.create_timer(disc_s, self._discover, clock=steady)
        self.get_logger().info(f"recording to {self.bag.bag_dir}")
        self._discover()

    def _on_set(self, params: list[Any]) -> SetParametersResult:
        names = ", ".join(x.name for x in params if x.name != "use_sim_time")
        if names:
            return SetParametersResult(successful=False, reason=f"{names}: read-only while recording")
        return SetParametersResult(successful=True)

    def _add_local(self, lt: LocalTopic) -> None:
        try:
            msgdef, type_hash = self.defs.get(lt.msgtype)
        except (ValueError, MessageDefinitionError) as exc:
            raise RecorderError(f"cannot record {lt.topic} ({lt.msgtype}): {exc}") from exc
        self.bag.add_topic(TopicInfo(lt.topic, lt.msgtype, (make_qos(lt.reliable, lt.latched, lt.depth),), msgdef,
                                     type_hash))
        self._local.add(lt.topic)
        self.get_logger().info(f"recording {lt.topic} [{lt.msgtype}] in-process")

    def record_local(self, topic: str, data: bytes, log_ns: int) -> None:
        """Write one serialized message of a local topic (see the class doc) at ``log_ns``."""
        self.bag.write(topic, data, log_ns, time.time_ns())

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs or topic in self._skipped or topic in self._local:
                continue
            if self._exclude is not None and self._exclude.search(topic):
                self._skipped.add(topic)
                continue
            pubs = self.get_publishers_info_by_topic(topic)
            if not pubs:
                continue  # only subscribers so far: no QoS to match yet
            self._subscribe(topic, types[0], [e.qos_profile for e in pubs])

    def _subscribe(self, topic: str, msgtype: str, pub_qos: list[QoSProfile]) -> None:
        try:
            cls = _msg_class(msgtype)
            msgdef, type_hash = self.defs.get(msgtype)
        except (ImportError, AttributeError, ValueError, MessageDefinitionError) as exc:
            self.get_logger().warning(f"not recording {topic} ({msgtype}): {exc}")
            self._skipped.add(topic)
            return
        reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in pub_qos)
        latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in pub_qos)
        depth = max(int(q.depth) for q in pub_qos) if latched else SUBSCRIPTION_DEPTH
        qos = QoSProfile(
            depth=max(depth, 1),
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
        )
        offered = tuple(_offered(q) for q in pub_qos)
        self.bag.add_topic(TopicInfo(topic, msgtype, offered, msgdef, type_hash))
        self._subs[topic] = self.create_subscription(cls, topic, partial(self._on_message, topic), qos, raw=True)
        self.get_logger().info(f"recording {topic} [{msgtype}]{' latched' if latched else ''}")

    def _on_message(self, topic: str, data: bytes) -> None:
        log_ns = self._time_source() if self._time_source is not None else self.get_clock().now().nanoseconds
        self.bag.write(topic, data, log_ns, time.time_ns())

    def drain(self) -> None:
        """Write every message already queued on every subscription (the executor takes one per
        subscription per wait, ~0.5 ms each: too slow for 1000+ lockstep steps per second)."""
        for topic, sub in list(self._subs.items()):
            while True:
                with sub.handle:
                    got = sub.handle.take_message(sub.msg_type, True)
                if got is None:
                    break
                self._on_message(topic, got[0])

    def _on_flush_timer(self) -> None:
        self.bag.maybe_flush(time.monotonic())

    def close(self) -> None:
        """Close the bag (summary + metadata.yaml) and log what was written."""
        if self.bag.is_open:
            stats = self.bag.stats()
            self.bag.close()
            self.get_logger().info(f"closed {self.bag.bag_dir}: {stats.message_count} messages")


def main(args: list[str] | None = None) -> None:
    """Entry point (``ros2 run agri_bringup recorder_node``)."""
    rclpy.init(args=args)
    node: RecorderNode | None = None
    try:
        node = RecorderNode()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
            node.drain()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        if rclpy.ok():
            raise  # a real failure; else a signal shut the context down under the executor: a normal stop
    except RecorderError as exc:
        print(f"recorder_node: {exc}", flush=True)
        raise SystemExit(2) from exc
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()

"""Write rosbag2 bags in MCAP storage, crash-tolerantly: the core of
agri_bringup's recorder_node and of ``./agri bag repair``.

Layout (the rosbag2 MCAP conventions, as ``ros2 bag record -s mcap`` writes them):

- a bag is a directory holding ``metadata.yaml`` and ``<name>_0.mcap``;
- the MCAP header profile is ``ros2``; each schema is named ``pkg/msg/Type`` with
  encoding ``ros2msg`` and the full message definition text (sub-messages after
  ``====`` / ``MSG: pkg/Type`` separators); each channel has message encoding
  ``cdr`` and metadata ``offered_qos_profiles`` (YAML) and ``topic_type_hash``
  (RIHS01);
- on close a ``rosbag2`` metadata record holds ``serialized_metadata`` (the bag
  information as YAML), and ``metadata.yaml`` is written beside the ``.mcap``.

Crash tolerance: the ``mcap`` writer is asked to close the open chunk and flush the
file to the kernel at least every ``flush_period_s`` (wall), so a SIGKILL loses at
most that much data (the page cache survives the process). ``fsync`` makes it
survive a power cut too, at a cost. A killed bag has no summary section and no
``metadata.yaml``; :func:`agri_analysis.bag_repair.repair_bag` rebuilds a copy.

Times: ``log_time_ns`` is the recorder's ROS clock (sim time when ``use_sim_time``),
``publish_time_ns`` the receive wall time (ns since the epoch).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from io import StringIO
from pathlib import Path
from typing import IO, Any

from mcap.writer import CompressionType, Writer
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2.metadata import dump_qos_v9
from ruamel.yaml import YAML

from agri_analysis.errors import RecorderError

BAG_VERSION = 9
"""rosbag2 metadata version written (Jazzy and later)."""
DEFAULT_CHUNK_SIZE_B = 256 * 1024
"""Chunk size limit (bytes); chunks close earlier on the flush period."""
DEFAULT_FLUSH_PERIOD_S = 0.25
"""Longest wall time data waits in memory before it reaches the file (s)."""
LIBRARY = "agri_analysis.bag_writer"

_ZERO = QosTime(0, 0)
_INFINITE = QosTime(0x7FFFFFFF, 0xFFFFFFFF)  # rmw's "infinite" duration as rosbag2 writes it


def make_qos(reliable: bool, transient_local: bool, depth: int) -> Qos:
    """A KEEP_LAST QoS profile with the given reliability, durability and depth."""
    return Qos(
        QosHistory.KEEP_LAST, int(depth),
        QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
        QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
        _INFINITE, _INFINITE, QosLiveliness.AUTOMATIC, _INFINITE, False,
    )


def _yaml_text(data: object) -> str:
    yaml = YAML(typ="safe")
    yaml.default_flow_style = False
    out = StringIO()
    yaml.dump(data, out)
    return out.getvalue()


def qos_yaml(profiles: Sequence[Qos]) -> str:
    """Offered QoS profiles as the YAML string of an MCAP channel's metadata."""
    return _yaml_text(dump_qos_v9(list(profiles))).strip() if profiles else ""


@dataclass(frozen=True)
class TopicInfo:
    """One recorded topic: name, type ``pkg/msg/Type``, offered QoS, definition."""

    name: str
    msgtype: str
    offered_qos: tuple[Qos, ...]
    msgdef: str
    type_hash: str = ""


@dataclass
class _Channel:
    info: TopicInfo
    channel_id: int
    count: int = 0


@dataclass
class BagStats:
    """Counts and time range of what a writer wrote (ns)."""

    message_count: int = 0
    start_ns: int = 2**63 - 1
    end_ns: int = 0
    per_topic: dict[str, int] = field(default_factory=dict)


def bag_metadata(
    mcap_name: str, topics: Sequence[TopicInfo], counts: Sequence[int], start_ns: int, end_ns: int
) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of ``metadata.yaml``."""
    total = int(sum(counts))
    if total == 0:
        start_ns, end_ns = 0, 0
    duration = max(0, end_ns - start_ns)
    return {
        "version": BAG_VERSION,
        "storage_identifier": "mcap",
        "relative_file_paths": [mcap_name],
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start_ns},
        "message_count": total,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.msgtype,
                    "serialization_format": "cdr",
                    "offered_qos_profiles": dump_qos_v9(list(t.offered_qos)),
                    "type_description_hash": t.type_hash,
                },
                "message_count": int(c),
            }
            for t, c in zip(topics, counts, strict=True)
        ],
        "compression_format": "",
        "compression_mode": "",
        "files": [
            {
                "path": mcap_name,
                "starting_time": {"nanoseconds_since_epoch": start_ns},
                "duration": {"nanoseconds": duration},
                "message_count": total,
            }
        ],
        "custom_data": None,
        "ros_distro": os.environ.get("ROS_DISTRO", "kilted"),
    }


class BagWriter:
    """A rosbag2 MCAP bag being written. Use :meth:`open`, :meth:`add_topic`,
    :meth:`write`, :meth:`maybe_flush` and :meth:`close` (or a ``with`` block).

    ``bag_dir`` must not exist. Not thread-safe: call it from one thread.
    """

    def __init__(
        self,
        bag_dir: str | Path,
        *,
        chunk_size_b: int = DEFAULT_CHUNK_SIZE_B,
        flush_period_s: float = DEFAULT_FLUSH_PERIOD_S,
        fsync: bool = False,
        compression: bool = True,
    ) -> None:
        if chunk_size_b <= 0:
            raise RecorderError(f"chunk_size_b must be > 0, got {chunk_size_b}")
        if not flush_period_s > 0:
            raise RecorderError(f"flush_period_s must be > 0, got {flush_period_s}")
        self.bag_dir = Path(bag_dir)
        self.mcap_path = self.bag_dir / f"{self.bag_dir.name}_0.mcap"
        self.chunk_size_b = int(chunk_size_b)
        self.flush_period_s = float(flush_period_s)
        self.fsync = fsync
        self.compression = CompressionType.ZSTD if compression else CompressionType.NONE
        self._file: IO[bytes] | None = None
        self._writer: Writer | None = None
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, _Channel] = {}
        self._order: list[_Channel] = []
        self._start_ns = 2**63 - 1
        self._end_ns = 0
        self._count = 0
        self._last_flush_s = 0.0
        self._dirty = False

    # -- lifecycle ---------------------------------------------------------
    def open(self, now_s: float = 0.0) -> BagWriter:
        """Create the bag directory and the ``.mcap`` (raises RecorderError if it exists)."""
        if self.bag_dir.exists():
            raise RecorderError(f"{self.bag_dir}: exists already; a bag is never overwritten")
        try:
            self.bag_dir.mkdir(parents=True)
            self._file = self.mcap_path.open("wb")
        except OSError as exc:
            raise RecorderError(f"{self.bag_dir}: cannot create the bag ({exc.strerror})") from exc
        self._writer = Writer(self._file, chunk_size=self.chunk_size_b, compression=self.compression)
        self._writer.start(profile="ros2", library=LIBRARY)
        self._last_flush_s = now_s
        self.flush()
        return self

    @property
    def is_open(self) -> bool:
        """True between :meth:`open` and :meth:`close`."""
        return self._writer is not None

    def __enter__(self) -> BagWriter:
        return self if self.is_open else self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- topics and messages ----------------------------------------------
    def has_topic(self, name: str) -> bool:
        """True when ``name`` has a channel."""
        return name in self._channels

    def add_topic(self, info: TopicInfo) -> None:
        """Register the schema (once per type) and the channel of a topic."""
        w = self._require()
        if info.name in self._channels:
            raise RecorderError(f"topic {info.name} is registered already")
        sid = self._schemas.get(info.msgtype)
        if sid is None:
            sid = w.register_schema(info.msgtype, "ros2msg", info.msgdef.encode("utf-8"))
            self._schemas[info.msgtype] = sid
        meta = {"offered_qos_profiles": qos_yaml(info.offered_qos), "topic_type_hash": info.type_hash}
        cid = w.register_channel(info.name, "cdr", sid, meta)
        ch = _Channel(info, cid)
        self._channels[info.name] = ch
        self._order.append(ch)

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Append one serialized (CDR) message of a registered topic."""
        w = self._require()
        ch = self._channels.get(topic)
        if ch is None:
            raise RecorderError(f"topic {topic} is not registered")
        pub = log_time_ns if publish_time_ns is None else publish_time_ns
        w.add_message(ch.channel_id, log_time=int(log_time_ns), data=data, publish_time=int(pub), sequence=ch.count)
        ch.count += 1
        self._count += 1
        self._start_ns = min(self._start_ns, int(log_time_ns))
        self._end_ns = max(self._end_ns, int(log_time_ns))
        self._dirty = True

    def maybe_flush(self, now_s: float) -> bool:
        """Flush when data waited ``flush_period_s`` or longer (``now_s``: a monotonic clock)."""
        if self._dirty and now_s - self._last_flush_s >= self.flush_period_s:
            self.flush()
            self._last_flush_s = now_s
            return True
        return False

    def flush(self) -> None:
        """Close the open chunk and push everything to the kernel (and disk if ``fsync``)."""
        w = self._require()
        w.flush()
        if self.fsync and self._file is not None:
            os.fsync(self._file.fileno())
        self._dirty = False

    def stats(self) -> BagStats:
        """What was written so far."""
        return BagStats(
            self._count, self._start_ns, self._end_ns, {c.info.name: c.count for c in self._order}
        )

    def close(self) -> None:
        """Write the summary, the rosbag2 metadata record and ``metadata.yaml``. Idempotent."""
        if self._writer is None:
            return
        topics = [c.info for c in self._order]
        counts = [c.count for c in self._order]
        info = bag_metadata(self.mcap_path.name, topics, counts, self._start_ns, self._end_ns)
        self._writer.add_metadata("rosbag2", {"serialized_metadata": _yaml_text(info).strip()})
        self._writer.finish()
        self._writer = None
        if self._file is not None:
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()
            self._file = None
        write_metadata_yaml(self.bag_dir, info)

    def _require(self) -> Writer:
        if self._writer is None:
            raise RecorderError(f"{self.bag_dir}: bag is not open")
        return self._writer


def write_metadata_yaml(bag_dir: Path, info: dict[str, Any]) -> None:
    """Write ``metadata.yaml`` atomically (temporary file, then rename)."""
    tmp = bag_dir / "metadata.yaml.tmp"
    tmp.write_text(_yaml_text({"rosbag2_bagfile_information": info}), encoding="utf-8")
    tmp.replace(bag_dir / "metadata.yaml")

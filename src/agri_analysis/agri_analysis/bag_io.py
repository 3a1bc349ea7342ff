"""Open rosbag2 bags read-only and iterate their messages, deserialised by rosbags.

Decoding needs only the bag: the message definitions stored in each MCAP schema
register the types (agri_msgs included), so no ROS installation is required.
Every failure is a :class:`BagError` naming the bag and the problem; the bag is
never modified.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag2 import ReaderError
from rosbags.serde import SerdeError

from agri_analysis.errors import BagError

NS_PER_S = 1_000_000_000


@dataclass(frozen=True)
class TopicSummary:
    """One topic of a bag: name, type, message count, offered QoS (rosbags Qos list)."""

    name: str
    msgtype: str
    count: int
    offered_qos: tuple[Any, ...]


@dataclass(frozen=True)
class BagSummary:
    """What ``./agri bag info`` prints."""

    path: Path
    storage: str
    start_ns: int
    end_ns: int
    message_count: int
    topics: tuple[TopicSummary, ...]

    @property
    def duration_s(self) -> float:
        """Time between the first and the last message (s)."""
        return max(0, self.end_ns - self.start_ns) / NS_PER_S

    def format(self) -> str:
        """Human-readable summary, like ``ros2 bag info``."""
        lines = [
            f"bag:       {self.path}",
            f"storage:   {self.storage}",
            f"duration:  {self.duration_s:.3f} s",
            f"start:     {self.start_ns / NS_PER_S:.3f} s",
            f"end:       {self.end_ns / NS_PER_S:.3f} s",
            f"messages:  {self.message_count}",
            "topics:",
        ]
        width = max((len(t.name) for t in self.topics), default=0)
        lines += [f"  {t.name:<{width}}  {t.count:>8}  {t.msgtype}" for t in self.topics]
        return "\n".join(lines)


def bag_dir(path: str | Path) -> Path:
    """The bag directory of ``path`` (a bag directory or a ``.mcap`` inside one)."""
    p = Path(path)
    if not p.exists():
        raise BagError(f"{p}: no such file or directory")
    if p.is_file() and p.suffix == ".mcap":
        p = p.parent
    if not p.is_dir():
        raise BagError(f"{p}: not a rosbag2 bag (expected a directory with metadata.yaml)")
    if not (p / "metadata.yaml").is_file():
        if any(p.glob("*.mcap")):
            raise BagError(f"{p}: no metadata.yaml (the recorder did not close it); run ./agri bag repair {p}")
        raise BagError(f"{p}: not a rosbag2 bag (no metadata.yaml)")
    return p


class BagReader:
    """A bag opened read-only (a context manager around rosbags' AnyReader)."""

    def __init__(self, path: str | Path) -> None:
        self.path = bag_dir(path)
        self._reader: AnyReader | None = None

    def __enter__(self) -> BagReader:
        try:
            self._reader = AnyReader([self.path])
            self._reader.open()
        except (AnyReaderError, ReaderError, OSError, KeyError, ValueError) as exc:
            self._reader = None
            raise BagError(f"{self.path}: cannot read the bag ({exc}); if it was cut short, run "
                           f"./agri bag repair {self.path}") from exc
        return self

    def __exit__(self, *exc: object) -> None:
        if self._reader is not None:
            self._reader.close()
            self._reader = None

    @property
    def reader(self) -> AnyReader:
        """The open rosbags reader."""
        if self._reader is None:
            raise BagError(f"{self.path}: bag is not open")
        return self._reader

    def summary(self) -> BagSummary:
        """Topics, types, counts and time range."""
        r = self.reader
        topics = tuple(
            TopicSummary(c.topic, c.msgtype, c.msgcount, tuple(getattr(c.ext, "offered_qos_profiles", ())))
            for c in sorted(r.connections, key=lambda c: c.topic)
        )
        count = sum(t.count for t in topics)
        return BagSummary(self.path, "mcap", r.start_time if count else 0, r.end_time if count else 0, count, topics)

    def topics(self) -> dict[str, str]:
        """Topic name -> message type of every connection."""
        return {c.topic: c.msgtype for c in self.reader.connections}

    def count(self, topics: Iterable[str]) -> int:
        """Number of messages on ``topics``."""
        wanted = set(topics)
        return sum(c.msgcount for c in self.reader.connections if c.topic in wanted)

    def raw_messages(self, topics: Iterable[str] | None = None) -> Iterator[tuple[str, str, int, bytes]]:
        """(topic, msgtype, log_time_ns, cdr bytes) in log-time order."""
        r = self.reader
        wanted = None if topics is None else set(topics)
        conns = [c for c in r.connections if wanted is None or c.topic in wanted]
        try:
            for conn, t_ns, raw in r.messages(connections=conns):
                yield conn.topic, conn.msgtype, int(t_ns), bytes(raw)
        except (AnyReaderError, ReaderError, OSError, ValueError) as exc:
            raise BagError(f"{self.path}: bag is corrupt or truncated ({exc}); run ./agri bag repair") from exc

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[tuple[str, int, Any]]:
        """(topic, log_time_ns, deserialised message) in log-time order."""
        r = self.reader
        for topic, msgtype, t_ns, raw in self.raw_messages(topics):
            try:
                msg = r.deserialize(raw, msgtype)
            except (SerdeError, ValueError, KeyError) as exc:
                raise BagError(f"{self.path}: cannot decode a {msgtype} on {topic} ({exc})") from exc
            yield topic, t_ns, msg

"""Rebuild a readable copy of a bag whose recorder died (SIGKILL, power cut).

A killed recorder leaves a ``.mcap`` without its summary section and no
``metadata.yaml``; its last chunk may be cut short. :func:`repair_bag` streams the
records that are complete (header, schemas, channels, every whole chunk), stops at
the first damaged record, and writes them to a *new* bag with the recorder's
writer, which adds the summary and ``metadata.yaml``. The original is never
modified.
"""

from __future__ import annotations

import contextlib
import shutil
import struct
from dataclasses import dataclass
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.rosbag2.metadata import parse_qos

from agri_analysis.bag_writer import BagWriter, TopicInfo
from agri_analysis.errors import BagError, RecorderError


@dataclass(frozen=True)
class RepairResult:
    """What a repair recovered."""

    source: Path
    output: Path
    messages: int
    topics: int
    complete: bool  # the source ended cleanly (nothing was cut off)
    last_log_time_ns: int


def find_mcap(path: Path) -> Path:
    """The single ``.mcap`` of a bag directory (or ``path`` itself when it is one)."""
    if path.is_file():
        if path.suffix != ".mcap":
            raise BagError(f"{path}: not an MCAP file")
        return path
    if not path.is_dir():
        raise BagError(f"{path}: no such file or directory")
    files = sorted(path.glob("*.mcap"))
    if len(files) != 1:
        raise BagError(f"{path}: expected one .mcap in the bag, found {len(files)}")
    return files[0]


def _topic_info(ch: Channel, schemas: dict[int, Schema], source: Path) -> TopicInfo:
    schema = schemas.get(ch.schema_id)
    if schema is None:
        raise BagError(f"{source}: channel {ch.topic} refers to a missing schema {ch.schema_id}")
    try:
        qos = tuple(parse_qos(ch.metadata.get("offered_qos_profiles", "")))
    except Exception:
        qos = ()
    return TopicInfo(ch.topic, schema.name, qos, schema.data.decode("utf-8"), ch.metadata.get("topic_type_hash", ""))


def repair_bag(source: str | Path, output: str | Path | None = None) -> RepairResult:
    """Write a repaired copy of ``source`` to ``output`` (default ``<source>_repaired``)."""
    src = Path(source)
    mcap_path = find_mcap(src)
    bag = mcap_path.parent if src.is_file() else src
    out = Path(output) if output is not None else bag.with_name(bag.name + "_repaired")
    if out.exists():
        raise BagError(f"{out}: exists already; choose another output")
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    topic_by_channel: dict[int, str] = {}
    writer = BagWriter(out)
    complete = True
    count = 0
    last_ns = 0
    try:
        writer.open()
        with mcap_path.open("rb") as f:
            reader = StreamReader(f, validate_crcs=True)
            try:
                for record in reader.records:
                    if isinstance(record, Schema):
                        schemas[record.id] = record
                    elif isinstance(record, Channel) and record.id not in channels:
                        channels[record.id] = record
                        if not writer.has_topic(record.topic):
                            writer.add_topic(_topic_info(record, schemas, mcap_path))
                        topic_by_channel[record.id] = record.topic
                    elif isinstance(record, Message):
                        topic = topic_by_channel.get(record.channel_id)
                        if topic is None:
                            continue
                        writer.write(topic, record.data, record.log_time, record.publish_time)
                        count += 1
                        last_ns = max(last_ns, record.log_time)
            except (McapError, EOFError, ValueError, OSError, KeyError, struct.error):
                complete = False  # a record was cut short: keep what came before it
    except (RecorderError, OSError) as exc:
        if writer.is_open:
            with contextlib.suppress(RecorderError, OSError):
                writer.close()
        shutil.rmtree(out, ignore_errors=True)  # nothing partial: a re-run would refuse the directory
        raise BagError(f"{out}: cannot write the repaired bag ({exc})") from exc
    finally:
        if writer.is_open:
            writer.close()
    if not channels:
        shutil.rmtree(out, ignore_errors=True)
        raise BagError(f"{mcap_path}: no channel could be recovered; not a usable MCAP bag")
    return RepairResult(bag, out, count, len(channels), complete, last_ns)

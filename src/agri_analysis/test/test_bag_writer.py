"""The recorder's bag writer: rosbag2 MCAP layout, flushes that make data durable
before close (what a SIGKILL keeps), refusals of bad use."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader

from agri_analysis.bag_writer import BagWriter, TopicInfo, make_qos
from agri_analysis.errors import MessageDefinitionError, RecorderError
from agri_analysis.msgdefs import MessageDefinitions

DEFS = MessageDefinitions()


def _info(topic: str = "/drone_0/state", msgtype: str = "agri_msgs/msg/DroneState", latched: bool = False) -> TopicInfo:
    text, rihs = DEFS.get(msgtype)
    return TopicInfo(topic, msgtype, (make_qos(True, latched, 1 if latched else 10),), text, rihs)


def _messages_on_disk(path: Path) -> list[Message]:
    """Messages a reader finds in a file that may not be closed (no summary)."""
    out = []
    with path.open("rb") as f:
        try:
            for rec in StreamReader(f).records:
                if isinstance(rec, Message):
                    out.append(rec)
        except Exception:  # the unclosed end
            pass
    return out


def test_definitions_cover_agri_and_standard_types() -> None:
    text, rihs = DEFS.get("agri_msgs/msg/FleetState")
    assert "MSG: agri_msgs/DroneState" in text
    assert "MSG: geometry_msgs/Vector3" in text
    assert rihs.startswith("RIHS01_")
    assert DEFS.knows("rosgraph_msgs/msg/Clock")
    with pytest.raises(MessageDefinitionError, match="no_such_pkg/msg/Nope"):
        DEFS.get("no_such_pkg/msg/Nope")


def test_layout_follows_rosbag2_conventions(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "b") as bag:
        bag.add_topic(_info())
        bag.add_topic(_info("/fleet/field", "agri_msgs/msg/Field", latched=True))
        for k in range(5):
            bag.write("/drone_0/state", b"\x00\x01\x00\x00" + bytes(8), 1_000 + k, 5_000 + k)
    meta = yaml.safe_load((tmp_path / "b" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "mcap"
    assert meta["relative_file_paths"] == ["b_0.mcap"]
    assert meta["message_count"] == 5
    assert meta["duration"]["nanoseconds"] == 4
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert counts == {"/drone_0/state": 5, "/fleet/field": 0}
    with (tmp_path / "b" / "b_0.mcap").open("rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None
        schemas = {s.name: s.encoding for s in summary.schemas.values()}
        assert schemas == {"agri_msgs/msg/DroneState": "ros2msg", "agri_msgs/msg/Field": "ros2msg"}
        chans = {c.topic: c for c in summary.channels.values()}
        assert chans["/fleet/field"].message_encoding == "cdr"
        assert "transient_local" in chans["/fleet/field"].metadata["offered_qos_profiles"]
        assert chans["/fleet/field"].metadata["topic_type_hash"].startswith("RIHS01_")
        assert "rosbag2" in {m.name for m in reader.iter_metadata()}
        times = [(m.log_time, m.publish_time) for _, _, m in reader.iter_messages()]
    assert times == [(1_000 + k, 5_000 + k) for k in range(5)]


def test_flush_period_bounds_what_an_unclosed_bag_loses(tmp_path: Path) -> None:
    bag = BagWriter(tmp_path / "b", flush_period_s=0.25).open(now_s=0.0)
    bag.add_topic(_info())
    for k in range(100):  # 100 Hz in fake monotonic time
        bag.write("/drone_0/state", bytes(16), k, k)
        bag.maybe_flush(now_s=k * 0.01)
    on_disk = _messages_on_disk(bag.mcap_path)
    # flushed at 0.25, 0.50, 0.75 s: only what came after the last flush is missing
    assert len(on_disk) == 76
    assert [m.sequence for m in on_disk] == list(range(76))
    bag.close()
    assert len(_messages_on_disk(bag.mcap_path)) == 100


def test_refusals(tmp_path: Path) -> None:
    (tmp_path / "exists").mkdir()
    with pytest.raises(RecorderError, match="exists already"):
        BagWriter(tmp_path / "exists").open()
    with pytest.raises(RecorderError, match="flush_period_s"):
        BagWriter(tmp_path / "x", flush_period_s=0.0)
    bag = BagWriter(tmp_path / "b").open()
    with pytest.raises(RecorderError, match="not registered"):
        bag.write("/nope", b"", 0)
    bag.add_topic(_info())
    with pytest.raises(RecorderError, match="registered already"):
        bag.add_topic(_info())
    bag.close()
    bag.close()  # idempotent
    with pytest.raises(RecorderError, match="not open"):
        bag.write("/drone_0/state", b"", 0)


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.binary(max_size=64), st.integers(0, 2**62)), max_size=40))
def test_payloads_and_times_round_trip(tmp_path_factory: pytest.TempPathFactory,
                                       items: list[tuple[bytes, int]]) -> None:
    path = tmp_path_factory.mktemp("h") / "b"
    with BagWriter(path, chunk_size_b=128) as bag:
        bag.add_topic(_info())
        for data, t in items:
            bag.write("/drone_0/state", data, t)
    with (path / "b_0.mcap").open("rb") as f:
        got = [(m.data, m.log_time) for _, _, m in make_reader(f).iter_messages(log_time_order=False)]
    assert got == items

"""Write-then-read round trips: every agri_msgs type written with the recorder's
bag writer reads back with the same values through rosbags AND mcap_ros2; a
truncated bag is refused and repaired into a readable copy; bad paths are refused."""

from __future__ import annotations

import importlib.util
import itertools
import shutil
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

import agri_msgs.msg as agri
from agri_analysis.bag_cli import main as bag_main
from agri_analysis.bag_io import BagReader
from agri_analysis.bag_repair import repair_bag
from agri_analysis.errors import BagError

_spec = importlib.util.spec_from_file_location("bagmaker", Path(__file__).with_name("bagmaker.py"))
assert _spec is not None
assert _spec.loader is not None
bagmaker = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bagmaker)

AGRI_TYPES = ("DroneCommand", "DroneState", "Field", "FleetCommand", "FleetState", "MissionStatus",
              "Obstacle", "PlanInfo", "Trajectory", "TrajectoryPoint")


def _module_class(type_name: str) -> Any:
    pkg, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def fill(msg: Any, counter: itertools.count[int]) -> Any:
    """Fill every field with distinct, exactly representable values (2 elements per sequence)."""
    for name, typ in msg.get_fields_and_field_types().items():
        if typ.startswith("sequence<"):
            inner = typ[len("sequence<"):-1]
            setattr(msg, name, [fill(_module_class(inner)(), counter) for _ in range(2)])
        elif "/" in typ:
            fill(getattr(msg, name), counter)
        elif typ == "boolean":
            setattr(msg, name, next(counter) % 2 == 1)
        elif typ == "string":
            setattr(msg, name, f"s{next(counter)}")
        elif typ in ("double", "float"):
            setattr(msg, name, next(counter) + 0.5)
        elif typ.startswith(("uint", "int")):
            setattr(msg, name, next(counter) % 200)
        else:
            raise AssertionError(f"unhandled field type {typ}")
    return msg


def same(orig: Any, other: Any, path: str = "") -> None:
    """Assert ``other`` (a rosbags or mcap_ros2 object) carries the values of ``orig``."""
    if hasattr(orig, "get_fields_and_field_types"):
        for name in orig.get_fields_and_field_types():
            same(getattr(orig, name), getattr(other, name), f"{path}.{name}")
    elif isinstance(orig, list):
        assert len(orig) == len(other), path
        for i, (a, b) in enumerate(zip(orig, other, strict=True)):
            same(a, b, f"{path}[{i}]")
    else:
        assert orig == other, f"{path}: {orig!r} != {other!r}"


@pytest.fixture
def every_type_bag(tmp_path: Path) -> tuple[Path, dict[str, Any]]:
    counter = itertools.count(1)
    msgs = {name: fill(getattr(agri, name)(), counter) for name in AGRI_TYPES}
    items = [(f"/test/{name}", m, 1_000_000 * (i + 1)) for i, (name, m) in enumerate(msgs.items())]
    return bagmaker.write_bag(tmp_path / "every", items), msgs


def test_every_agri_type_reads_back_through_rosbags(every_type_bag: tuple[Path, dict[str, Any]]) -> None:
    bag, msgs = every_type_bag
    seen = {}
    with BagReader(bag) as r:
        for topic, _, m in r.messages():
            seen[topic.rsplit("/", 1)[1]] = m
    assert set(seen) == set(AGRI_TYPES)
    for name, orig in msgs.items():
        same(orig, seen[name], name)


def test_every_agri_type_reads_back_through_mcap_ros2(every_type_bag: tuple[Path, dict[str, Any]]) -> None:
    bag, msgs = every_type_bag
    with next(bag.glob("*.mcap")).open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        seen = {ch.topic.rsplit("/", 1)[1]: m for _, ch, _, m in reader.iter_decoded_messages()}
    assert set(seen) == set(AGRI_TYPES)
    for name, orig in msgs.items():
        same(orig, seen[name], name)


def test_metadata_and_qos_are_recorded(every_type_bag: tuple[Path, dict[str, Any]]) -> None:
    bag, _ = every_type_bag
    with BagReader(bag) as r:
        s = r.summary()
    assert s.message_count == len(AGRI_TYPES)
    assert {t.msgtype for t in s.topics} == {f"agri_msgs/msg/{n}" for n in AGRI_TYPES}
    assert all(len(t.offered_qos) == 1 for t in s.topics)
    assert s.duration_s == pytest.approx((len(AGRI_TYPES) - 1) * 1e-3)


def _truncated_copy(bag: Path, dest: Path, keep_fraction: float) -> Path:
    dest.mkdir()
    src = next(bag.glob("*.mcap"))
    data = src.read_bytes()
    (dest / src.name).write_bytes(data[: int(len(data) * keep_fraction)])
    shutil.copy(bag / "metadata.yaml", dest / "metadata.yaml")
    return dest


def test_truncated_bag_is_refused_then_repaired(tmp_path: Path) -> None:
    states = [("/drone_0/state", bagmaker.state_msg(0, k, k * 0.01, (k, 0, 5)), k * 10_000_000) for k in range(3000)]
    bag = bagmaker.write_bag(tmp_path / "full", states)
    cut = _truncated_copy(bag, tmp_path / "cut", 0.6)
    before = (cut / next(cut.glob("*.mcap")).name).read_bytes()
    with pytest.raises(BagError, match="repair"), BagReader(cut) as r:
        list(r.messages())
    res = repair_bag(cut)
    assert (cut / next(cut.glob("*.mcap")).name).read_bytes() == before  # original untouched
    assert not res.complete
    with BagReader(res.output) as r:
        steps = [m.step for _, _, m in r.messages()]
    assert 0 < len(steps) < 3000
    assert steps == list(range(len(steps)))  # a prefix, nothing reordered or invented
    assert res.messages == len(steps)


def test_repair_of_a_complete_bag_keeps_everything(every_type_bag: tuple[Path, dict[str, Any]], tmp_path: Path) -> None:
    bag, _ = every_type_bag
    res = repair_bag(bag, tmp_path / "copy")
    assert res.complete
    assert res.messages == len(AGRI_TYPES)
    with pytest.raises(BagError, match="exists"):
        repair_bag(bag, tmp_path / "copy")


@pytest.mark.parametrize("kind", ["missing", "file", "empty_dir", "garbage_mcap"])
def test_bad_paths_exit_2(tmp_path: Path, kind: str, capsys: pytest.CaptureFixture[str]) -> None:
    p = tmp_path / "x"
    if kind == "file":
        p.write_text("hello")
    elif kind == "empty_dir":
        p.mkdir()
    elif kind == "garbage_mcap":
        p.mkdir()
        (p / "x_0.mcap").write_bytes(b"not an mcap at all")
    assert bag_main(["info", str(p)]) == 2
    assert bag_main(["repair", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2
    assert all(str(p) in line for line in err)
    assert not (tmp_path / "x_repaired").exists()

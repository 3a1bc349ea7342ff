"""``./agri bag play`` graph test: a synthetic bag is replayed while recorder_node
records it; every message comes back in order, the latched field stays latched,
/clock is republished, and playback never runs ahead of the recorded timing / rate."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rosgraph_msgs.msg import Clock
from shapely.geometry import box

from agri_analysis.bag_io import BagReader
from agri_common.field import Field
from agri_common.launch import NodeProcess, node_argv, ros_param_args
from agri_common.msg_convert import field_to_msg, seconds_to_time

_spec = importlib.util.spec_from_file_location("bagmaker", Path(__file__).with_name("bagmaker.py"))
assert _spec is not None
assert _spec.loader is not None
bagmaker = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bagmaker)

N = 150
RATE = 2.0


def _source_bag(path: Path) -> Path:
    items: list[tuple[str, object, int]] = [("/fleet/field", field_to_msg(Field(box(0, 0, 20, 10))), 0)]
    for k in range(N):
        t_ns = 10_000_000 * (k + 1)
        items.append(("/clock", Clock(clock=seconds_to_time(t_ns * 1e-9)), t_ns))
        items.append(("/drone_0/state", bagmaker.state_msg(0, k, t_ns * 1e-9, (k, 0, 5)), t_ns))
    return bagmaker.write_bag(path, items)


@pytest.mark.graph
def test_play_republishes_everything_in_order(tmp_path: Path) -> None:
    src = _source_bag(tmp_path / "src")
    out = tmp_path / "rec"
    args = ros_param_args({"bag_path": str(out), "exclude_regex": "^/(rosout|parameter_events)$"})
    rec = NodeProcess(node_argv("agri_bringup", "recorder_node", ros_args=args), tmp_path / "rec.log").start()
    try:
        time.sleep(1.0)
        play = subprocess.run(
            [sys.executable, "-m", "agri_analysis.bag_cli", "play", str(src), "--rate", str(RATE), "--delay", "4"],
            capture_output=True, text=True, timeout=120, check=False,
        )
        assert play.returncode == 0, play.stderr
        time.sleep(0.5)
    finally:
        rec.stop()
    with BagReader(out) as r:
        topics = {t.name: t for t in r.summary().topics}
        states = [(t, m.step) for _, t, m in r.messages(["/drone_0/state"])]
        clocks = [m.clock.sec * 10**9 + m.clock.nanosec for _, _, m in r.messages(["/clock"])]
    assert [s for _, s in states] == list(range(N))
    assert clocks == [10_000_000 * (k + 1) for k in range(N)]
    assert topics["/fleet/field"].count == 1
    assert topics["/fleet/field"].offered_qos[0].durability.name == "TRANSIENT_LOCAL"
    span_s = (states[-1][0] - states[0][0]) * 1e-9
    assert span_s >= 0.99 * (N - 1) * 0.01 / RATE  # never ahead of the recorded timing

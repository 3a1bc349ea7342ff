"""CPU timeline of the fleet bench: sampling /proc and splitting start-up from flying."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from agri_bringup.proc_cpu import CpuTimeline, process_cpu_s, read_pid_files


def test_own_cpu_grows_with_work() -> None:
    before = process_cpu_s(os.getpid())
    assert before is not None
    end = time.process_time() + 0.05
    while time.process_time() < end:
        pass
    after = process_cpu_s(os.getpid())
    assert after is not None
    assert after > before


def test_gone_process_has_no_cpu(tmp_path: Path) -> None:
    assert process_cpu_s(2**22 + 12345) is None  # above the kernel's pid_max default
    (tmp_path / "sim.pid").write_text("123\n")
    (tmp_path / "bad.pid").write_text("not a pid\n")
    assert read_pid_files(tmp_path) == {"sim": 123}


@given(st.lists(st.floats(0.0, 10.0), min_size=2, max_size=30), st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_split_adds_up_to_the_cumulative_cpu(increments: list[float], a: float, b: float) -> None:
    tl = CpuTimeline()
    cpu = 0.0
    for i, inc in enumerate(increments):
        cpu += inc
        tl.add("n", float(i), cpu)
    t_end = (len(increments) - 1) * max(a, b)
    t_start = (len(increments) - 1) * min(a, b)
    before, during = tl.split(t_start, t_end)
    assert before["n"] + during["n"] == pytest.approx(tl.at("n", t_end), abs=2e-3)
    assert during["n"] >= -1e-3
    assert tl.at("n", -1.0) == 0.0
    assert tl.last("n") == cpu


def test_samples_must_not_go_back_in_time() -> None:
    tl = CpuTimeline()
    tl.add("n", 2.0, 1.0)
    with pytest.raises(ValueError, match="older"):
        tl.add("n", 1.0, 1.5)
    with pytest.raises(ValueError, match="before start"):
        tl.split(3.0, 2.0)

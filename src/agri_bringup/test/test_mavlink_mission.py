"""The mission co-simulation's bookkeeping (the flights themselves: tests/test_mavlink_mission_cosim.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from agri_bringup import bench_mavlink_mission
from agri_bringup.mavlink_mission import Flight, tracking_errors
from agri_common.trajectory import Trajectory
from agri_common.types import Phase


def _line(n: int = 101) -> Trajectory:
    t = np.linspace(0.0, 10.0, n)
    pos = np.zeros((n, 3))
    pos[:, 0] = t
    pos[:, 2] = 5.0
    vel = np.zeros((n, 3))
    vel[:, 0] = 1.0
    phase = np.full(n, int(Phase.SPRAY))
    phase[:10] = int(Phase.TAKEOFF)
    phase[-10:] = int(Phase.LANDING)
    return Trajectory(t_s=t, position_m=pos, velocity_mps=vel, acceleration_mps2=np.zeros((n, 3)),
                      yaw_rad=np.zeros(n), yaw_rate_radps=np.zeros(n), spray=np.ones(n, dtype=bool),
                      phase=phase.astype(np.uint8))


def test_tracking_errors_skip_takeoff_landing_and_the_outside_of_the_window() -> None:
    ref = _line()
    times = np.array([0.5, 2.0, 3.0, 4.0, 9.5])  # 0.5 take-off, 9.5 landing
    pos = np.array([[0.5, 0.0, 5.0], [2.0, 0.3, 5.0], [3.0, 0.0, 5.4], [4.0, 0.0, 5.0], [9.5, 9.0, 5.0]])
    errs, kept = tracking_errors(times, pos, ref, 1.0, 3.5)
    assert kept.tolist() == [2.0, 3.0]
    assert errs == pytest.approx([0.3, 0.4])


def test_flight_summaries() -> None:
    f = Flight((np.array([0.1, 0.3, 0.2]), np.array([0.05])), (np.array([1.0, 2.0, 3.0]), np.array([7.0])))
    assert f.max_m() == pytest.approx([0.3, 0.05])
    assert f.rms_m() == pytest.approx([np.sqrt((0.01 + 0.09 + 0.04) / 3), 0.05])
    assert f.worst_time_s() == [2.0, 7.0]


def test_bench_refuses_a_bad_window_and_writes_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r.json"
    assert bench_mavlink_mission.main(["--json", str(out), "--t-end", "-1"]) == 2
    assert "--t-end" in capsys.readouterr().err
    assert not out.exists()

"""Separation when one drone runs late: lanes apart in space keep it, legs in trail lose it."""

from __future__ import annotations

import numpy as np
import pytest

from agri_common.types import Phase
from agri_formation.desync import desync_separation


def _fleet(y_m: list[float], x_lag_m: list[float], n: int = 400, speed_mps: float = 4.0) -> np.ndarray:
    t = 0.01 * np.arange(n)
    return np.stack([np.stack([speed_mps * t - lag, np.full(n, y), np.full(n, 5.0)], axis=1)
                     for y, lag in zip(y_m, x_lag_m, strict=True)])


def test_parallel_lanes_keep_their_spacing_whoever_runs_late() -> None:
    pos = _fleet([0.0, 6.0], [0.0, 0.0])
    out = desync_separation(pos, np.full(pos.shape[1], int(Phase.SPRAY), np.uint8), 0.01, 2.0)
    assert out[Phase.SPRAY].distance_m == pytest.approx(6.0)


def test_drones_in_trail_meet_when_the_leader_runs_a_gap_late() -> None:
    pos = _fleet([0.0, 0.0], [0.0, 4.8])  # drone 1 flies 4.8 m (1.2 s) behind drone 0 on the same line
    phase = np.full(pos.shape[1], int(Phase.TRANSIT), np.uint8)
    near = desync_separation(pos, phase, 0.01, 1.0)
    assert near[Phase.TRANSIT].distance_m == pytest.approx(0.8, abs=1e-6)  # 1 s late: 0.8 m left
    met = desync_separation(pos, phase, 0.01, 1.5)
    assert met[Phase.TRANSIT].distance_m == pytest.approx(0.0, abs=1e-6)
    assert met[Phase.TRANSIT].late_drone == 0
    assert met[Phase.TRANSIT].late_by_s == pytest.approx(1.2)


def test_take_off_and_landing_are_left_out() -> None:
    pos = _fleet([0.0, 0.0], [0.0, 0.0])  # on top of each other ...
    phase = np.full(pos.shape[1], int(Phase.TAKEOFF), np.uint8)  # ... but only on the ground phases
    assert desync_separation(pos, phase, 0.01, 1.0) == {}


def test_every_airborne_phase_gets_its_own_closest_approach() -> None:
    pos = _fleet([0.0, 0.0], [0.0, 4.8])  # in trail: ~0.8 m apart at 1 s, in TRANSIT only
    pos[1, 200:, 1] = 6.0  # from sample 200 on, drone 1 flies its own lane 6 m aside
    phase = np.full(pos.shape[1], int(Phase.TRANSIT), np.uint8)
    phase[250:] = int(Phase.SPRAY)
    out = desync_separation(pos, phase, 0.01, 1.0)
    assert out[Phase.TRANSIT].distance_m == pytest.approx(0.8, abs=1e-6)
    assert out[Phase.SPRAY].distance_m == pytest.approx(np.hypot(6.0, 0.8))  # not dropped: TRANSIT is closer

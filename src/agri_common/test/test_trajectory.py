"""Trajectory validation, sampling and message round trip."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_common.errors import TrajectoryError
from agri_common.trajectory import LEADER_ID, Trajectory
from agri_common.types import Phase


def line_trajectory(n: int = 11, dt_s: float = 0.1, speed_mps: float = 2.0) -> Trajectory:
    t = np.arange(n) * dt_s
    pos = np.stack([speed_mps * t, np.zeros(n), np.full(n, 5.0)], axis=1)
    vel = np.tile([speed_mps, 0.0, 0.0], (n, 1))
    return Trajectory(
        t_s=t, position_m=pos, velocity_mps=vel, acceleration_mps2=np.zeros((n, 3)),
        yaw_rad=np.zeros(n), yaw_rate_radps=np.zeros(n), spray=np.ones(n, bool),
        phase=np.full(n, Phase.SPRAY, np.uint8),
    )


def test_line_properties() -> None:
    tr = line_trajectory()
    assert tr.n == 11
    assert tr.duration_s == pytest.approx(1.0)
    assert tr.path_length_m() == pytest.approx(2.0)
    assert tr.drone_id == LEADER_ID
    assert not tr.position_m.flags.writeable


def test_sample_interpolates_and_holds_the_end() -> None:
    tr = line_trajectory()
    mid = tr.sample(0.25)
    np.testing.assert_allclose(mid.position_m, [0.5, 0.0, 5.0])
    assert mid.spray
    assert mid.phase == Phase.SPRAY
    end = tr.sample(5.0)
    np.testing.assert_allclose(end.position_m, [2.0, 0.0, 5.0])
    np.testing.assert_allclose(end.velocity_mps, 0.0)
    assert not end.spray
    start = tr.sample(-1.0)
    np.testing.assert_allclose(start.position_m, [0.0, 0.0, 5.0])


def test_sampling_at_nan_is_a_clear_error() -> None:
    with pytest.raises(TrajectoryError, match="NaN"):
        line_trajectory().sample(math.nan)


def test_yaw_interpolation_takes_the_short_way_round() -> None:
    tr = line_trajectory(n=2, dt_s=1.0)
    tr = Trajectory(
        t_s=tr.t_s, position_m=tr.position_m, velocity_mps=tr.velocity_mps,
        acceleration_mps2=tr.acceleration_mps2, yaw_rad=np.array([math.pi - 0.1, -math.pi + 0.1]),
        yaw_rate_radps=np.zeros(2), spray=tr.spray, phase=tr.phase,
    )
    yaw = tr.sample(0.5).yaw_rad
    assert abs(abs(yaw) - math.pi) < 1e-9


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda d: d.update(t_s=np.array([])), "empty"),
        (lambda d: d.update(t_s=np.array([0.0, 0.2, 0.1])), "strictly increase"),
        (lambda d: d["position_m"].__setitem__((1, 0), np.nan), "NaN"),
        (lambda d: d.update(yaw_rad=np.zeros(2)), "shape"),
    ],
)
def test_malformed_trajectories_are_refused(mutate: object, message: str) -> None:
    n = 3
    data = {
        "t_s": np.array([0.0, 0.1, 0.2]), "position_m": np.zeros((n, 3)), "velocity_mps": np.zeros((n, 3)),
        "acceleration_mps2": np.zeros((n, 3)), "yaw_rad": np.zeros(n), "yaw_rate_radps": np.zeros(n),
        "spray": np.zeros(n, bool), "phase": np.zeros(n, np.uint8),
    }
    mutate(data)  # type: ignore[operator]
    with pytest.raises(TrajectoryError, match=message):
        Trajectory(**data)  # type: ignore[arg-type]


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(0.001, 10.0), min_size=1, max_size=40), st.floats(-100, 100), st.integers(0, 7))
def test_message_round_trip_preserves_values(dts: list[float], x0: float, drone: int) -> None:
    from agri_common.msg_convert import trajectory_from_msg, trajectory_to_msg

    t = np.cumsum([0.0, *dts])
    n = t.size
    rng = np.random.default_rng(n)
    tr = Trajectory(
        t_s=np.round(t, 6), position_m=rng.normal(x0, 10, (n, 3)), velocity_mps=rng.normal(0, 3, (n, 3)),
        acceleration_mps2=rng.normal(0, 1, (n, 3)), yaw_rad=rng.uniform(-3, 3, n),
        yaw_rate_radps=rng.normal(0, 1, n), spray=rng.random(n) > 0.5, phase=rng.integers(0, 7, n).astype(np.uint8),
        drone_id=drone, plan_id=7,
    )
    back = trajectory_from_msg(trajectory_to_msg(tr))
    np.testing.assert_allclose(back.t_s, tr.t_s, atol=1e-9)
    np.testing.assert_array_equal(back.position_m, tr.position_m)
    np.testing.assert_array_equal(back.velocity_mps, tr.velocity_mps)
    np.testing.assert_array_equal(back.spray, tr.spray)
    np.testing.assert_array_equal(back.phase, tr.phase)
    assert (back.drone_id, back.plan_id) == (drone, 7)

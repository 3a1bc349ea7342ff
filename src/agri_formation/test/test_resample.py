"""The time law's later rounds: the first round's detours carried to the resampled samples."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_common.field import field_from_dict
from agri_formation import fanout
from agri_formation.config import FormationConfig
from agri_formation.demo_leader import boustrophedon_leader
from agri_formation.resample_kernels import changing_kernel, hermite_slopes, resampled_kernel
from agri_formation.timelaw import kinematics


def _resample(tau: np.ndarray, s0: np.ndarray, tau_j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    m = tau_j.shape[0]
    xy = np.stack([np.linspace(0.0, 10.0, m), np.zeros(m)], axis=1)
    axis = np.tile([0.0, 1.0], (m, 1))
    s, pos = np.empty((s0.shape[0], m)), np.empty((s0.shape[0], m, 3))
    slopes, moving = np.empty_like(s0), np.empty(tau.shape[0], dtype=np.bool_)
    hermite_slopes(tau, s0, slopes, moving)
    resampled_kernel(tau, s0, slopes, moving, tau_j, xy, axis, np.full(m, 5.0), s, pos)
    np.testing.assert_array_equal(pos[..., 0], np.broadcast_to(xy[:, 0], s.shape))
    np.testing.assert_array_equal(pos[..., 1], s)  # xy + s * axis, axis (0, 1)
    assert np.all(pos[..., 2] == 5.0)
    return s, pos


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 60), st.integers(1, 300))
def test_resampled_samples_stay_between_their_neighbours(seed: int, n_lead: int, n_new: int) -> None:
    rng = np.random.default_rng(seed)
    tau = np.cumsum(rng.uniform(0.005, 0.02, n_lead))
    s0 = np.cumsum(rng.normal(0.0, 0.05, (3, n_lead)), axis=1)
    s0[1] = 6.0  # a clear lane
    tau_j = np.sort(rng.uniform(tau[0], tau[-1], n_new))
    s, _ = _resample(tau, s0, tau_j)
    q = np.clip(np.searchsorted(tau, tau_j, side="right") - 1, 0, n_lead - 2)
    lo = np.minimum(s0[:, q], s0[:, q + 1])
    hi = np.maximum(s0[:, q], s0[:, q + 1])
    assert np.all((s >= lo) & (s <= hi))
    assert np.all(s[1] == 6.0)  # a clear lane keeps its offset exactly


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(3, 60))
def test_resampling_at_the_leader_samples_is_the_first_round(seed: int, n_lead: int) -> None:
    rng = np.random.default_rng(seed)
    tau = np.cumsum(rng.uniform(0.005, 0.02, n_lead))
    s0 = rng.normal(0.0, 1.0, (2, n_lead))
    s, _ = _resample(tau, s0, tau.copy())
    np.testing.assert_array_equal(s, s0)


def test_a_line_is_resampled_on_the_line() -> None:
    tau = np.arange(20) * 0.01
    s0 = np.stack([3.0 - 2.0 * tau, 1.0 + 0.5 * tau])
    tau_j = np.linspace(0.0, tau[-1], 57)
    s, _ = _resample(tau, s0, tau_j)
    np.testing.assert_allclose(s, np.stack([3.0 - 2.0 * tau_j, 1.0 + 0.5 * tau_j]), atol=1e-12)


def test_a_resampled_plan_that_fails_a_check_is_planned_again_exactly(monkeypatch: pytest.MonkeyPatch) -> None:
    fld = field_from_dict({"name": "pole", "boundary": [[0, 0], [40, 0], [40, 18], [0, 18]],
                           "obstacles": [{"name": "pole", "center": [20, 4], "radius_m": 1.0}]})
    leader, cfg = boustrophedon_leader((0.0, 40.0), (9.0,)), FormationConfig(n_drones=3)
    exact_part = fanout.formation_part

    def exact_only(*args: object, **kwargs: object) -> fanout.FormationPart:
        return exact_part(*args, **{**kwargs, "exact": True})  # type: ignore[arg-type]

    monkeypatch.setattr(fanout, "formation_part", exact_only)
    want = fanout.fan_out(leader, fld, cfg)
    monkeypatch.undo()
    real = fanout.resampled_lateral_kernel

    def into_the_pole(*args: np.ndarray) -> None:
        real(*args)
        args[-1][0, :] = args[-1][0, 0]  # drone 0 keeps its lane, through the pole's keep-out

    monkeypatch.setattr(fanout, "resampled_lateral_kernel", into_the_pole)
    got = fanout.fan_out(leader, fld, cfg)
    assert got.min_clearance_m >= cfg.tracking_buffer_m - 1e-9
    for a, b in zip(got.trajectories, want.trajectories, strict=True):
        np.testing.assert_array_equal(a.position_m, b.position_m)
        np.testing.assert_array_equal(a.spray, b.spray)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(4, 80), st.booleans())
def test_kinematics_with_the_changing_mask_moves_where_it_did(seed: int, m: int, path_frame: bool) -> None:
    rng = np.random.default_rng(seed)
    t = np.arange(m) * 0.01
    leader = np.cumsum(rng.normal(0.04, 0.01, (m, 2)), axis=0) + 30.0
    s = np.repeat(np.array([-6.0, 0.0, 6.0])[:, None], m, axis=1)
    a, b = sorted(rng.integers(0, m, 2))
    s[0, a:b] += np.sin(np.linspace(0.0, np.pi, b - a)) * rng.uniform(0.0, 2.0)  # one detour
    yaw = np.cumsum(rng.normal(0.0, 0.05, m)) if path_frame else np.zeros(m)
    axis = np.ascontiguousarray(np.stack([-np.sin(yaw), np.cos(yaw)], axis=1))
    pos = np.zeros((3, m, 3))
    pos[..., :2] = leader[None] + s[..., None] * axis[None]
    changing = np.empty(m - 1, dtype=np.bool_)
    changing_kernel(s, axis, changing)
    sp0, acc0, mv0 = kinematics(t, pos, leader)
    sp1, acc1, mv1 = kinematics(t, pos, leader, changing)
    np.testing.assert_array_equal(mv1, mv0)
    np.testing.assert_allclose(acc1[mv1], acc0[mv0], rtol=1e-12)  # other windows: rounding only
    np.testing.assert_allclose(sp1, sp0, rtol=1e-9)

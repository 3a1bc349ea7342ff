"""Unit tests of the formation core: offsets, config validation, envelopes, the 1-D line solve."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_common.errors import AgriError, TrajectoryError
from agri_common.field import field_from_dict
from agri_common.trajectory import Trajectory
from agri_formation.config import FormationConfig, MissionConfig, OffsetFrame, lateral_offsets_m
from agri_formation.deform import solve_line
from agri_formation.demo_leader import boustrophedon_leader
from agri_formation.errors import FormationConfigError, FormationError
from agri_formation.fanout import fan_out
from agri_formation.lateral import envelope, field_limits, keepout_chords, lateral_axes
from agri_formation.mission import progress_profile


def test_offsets_are_multiples_of_the_spray_diameter() -> None:
    assert lateral_offsets_m(5, 6.0) == (-12.0, -6.0, 0.0, 6.0, 12.0)
    assert lateral_offsets_m(2, 6.0) == (-3.0, 3.0)


@pytest.mark.parametrize("spacing", [0.0, -6.0, float("nan")])
def test_bad_spacing_is_rejected(spacing: float) -> None:
    with pytest.raises(FormationConfigError, match="spacing_m"):
        FormationConfig(spacing_m=spacing)


def test_config_errors_are_value_errors() -> None:
    with pytest.raises(ValueError, match="n_drones"):
        FormationConfig(n_drones=0)
    assert issubclass(FormationConfigError, AgriError)
    with pytest.raises(FormationConfigError, match="below min_separation_m"):
        FormationConfig(spacing_m=3.0)
    with pytest.raises(FormationConfigError, match="homes_xy_m"):
        MissionConfig(homes_xy_m=((0.0, float("nan")),))


def test_lateral_axes_world_and_path() -> None:
    yaw = np.array([0.0, np.pi / 2, np.pi])
    spray = np.array([True, False, True])
    world = lateral_axes(yaw, spray, OffsetFrame.WORLD)
    np.testing.assert_allclose(world, [[0, 1]] * 3, atol=1e-12)
    path = lateral_axes(yaw, spray, OffsetFrame.PATH)
    np.testing.assert_allclose(path, [[0, 1], [-1, 0], [0, -1]], atol=1e-12)


def test_keepout_chord_of_a_disc_on_the_line() -> None:
    c, h, w = keepout_chords(np.array([[0.0, 0.0], [10.0, 0.0]]), np.array([[0.0, 1.0], [0.0, 1.0]]),
                             np.array([[3.0, 5.0]]), np.array([5.0]))
    np.testing.assert_allclose(c[:, 0], [5.0, 5.0])
    assert h[0, 0] == pytest.approx(4.0)
    assert np.isnan(h[1, 0])
    assert abs(w[0, 0]) == pytest.approx(3.0)


def test_field_limits_of_a_rectangle() -> None:
    from shapely.geometry import box

    lo, hi = field_limits(np.array([[5.0, 2.0]]), np.array([[0.0, 1.0]]), box(0, 0, 10, 10))
    assert (lo[0], hi[0]) == (pytest.approx(-2.0), pytest.approx(8.0))


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(0.0, 10.0), min_size=5, max_size=60), st.floats(0.2, 2.0))
def test_envelope_bounds_the_requirement_without_overshoot(values: list[float], slope: float) -> None:
    r = np.array(values)
    coord = np.arange(r.size) * 0.5
    e = envelope(r, coord, slope, 1.0)
    assert np.all(e >= r - 1e-12)
    assert e.max() <= r.max() + 1e-12
    assert np.all(np.abs(np.diff(e)) <= slope * 0.5 * (1 + 1e-9) + 1e-12) or r.max() == 0.0


def test_envelope_is_zero_far_from_the_requirement() -> None:
    r = np.zeros(200)
    r[100] = 1.0
    e = envelope(r, np.arange(200) * 0.1, 1.0, 2.0)
    assert e[100] == 1.0
    assert np.all(e[:79] == 0.0)
    assert np.all(e[122:] == 0.0)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(-20, 20), min_size=5, max_size=5), st.lists(st.floats(-20, 20), min_size=5, max_size=5))
def test_solve_line_meets_bounds_or_spacing(lower: list[float], upper: list[float]) -> None:
    offsets = np.array([-12.0, -6.0, 0.0, 6.0, 12.0])
    lo = np.where(np.array(lower) > offsets, np.array(lower), -np.inf)
    up = np.where(np.array(upper) < offsets, np.array(upper), np.inf)
    up = np.where(np.isfinite(lo), np.inf, up)  # one side per drone
    s = solve_line(offsets, lo, up, 4.0)
    only_lower = np.all(~np.isfinite(up))
    if only_lower:
        assert np.all(s >= lo - 1e-9)
        assert np.all(np.diff(s) >= 4.0 - 1e-9)


def test_progress_profile_ends_on_a_sample_within_limits() -> None:
    lam = progress_profile(30.0, 4.0, 1.0, 0.01)
    assert lam[-1] == 1.0
    v = np.diff(np.concatenate(([0.0], lam))) * 30.0 / 0.01
    assert v.max() <= 4.0 + 1e-6
    assert np.all(np.diff(lam) >= 0.0)


def _open_field() -> object:
    return field_from_dict({"name": "open", "boundary": [[0, 0], [60, 0], [60, 30], [0, 30]]})


def test_more_drones_than_the_field_holds() -> None:
    leader = boustrophedon_leader((0.0, 60.0), (15.0,))
    with pytest.raises(FormationConfigError, match=r"30\.0 m wide"):
        fan_out(leader, _open_field(), FormationConfig(n_drones=6))


def test_empty_and_bad_leaders_are_rejected() -> None:
    with pytest.raises(TrajectoryError, match="empty"):
        Trajectory(np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0),
                   np.zeros(0, bool), np.zeros(0, np.uint8))
    one = boustrophedon_leader((0.0, 60.0), (15.0,))
    single = Trajectory(one.t_s[:1], one.position_m[:1], one.velocity_mps[:1], one.acceleration_mps2[:1],
                        one.yaw_rad[:1], one.yaw_rate_radps[:1], one.spray[:1], one.phase[:1])
    with pytest.raises(FormationError, match="at least 2"):
        fan_out(single, _open_field())


def test_open_field_lanes_are_exact_and_synchronised() -> None:
    leader = boustrophedon_leader((0.0, 60.0), (15.0,))
    plan = fan_out(leader, _open_field())
    assert plan.deformed == (False,) * 5
    mid = plan.formation_slice
    lead = plan.trajectories[2].position_m[mid]
    np.testing.assert_allclose(lead[:, :2], leader.position_m[:, :2], atol=1e-9)
    for i, tr in enumerate(plan.trajectories):
        np.testing.assert_allclose(tr.t_s, plan.trajectories[0].t_s)
        np.testing.assert_allclose(tr.position_m[mid, 1], 3.0 + 6.0 * i, atol=1e-9)
    from agri_formation.checks import min_separation_m

    pos = np.stack([tr.position_m[mid] for tr in plan.trajectories])
    assert min_separation_m(pos) == pytest.approx(6.0)
    assert plan.min_separation_m >= 4.0

"""Transit and return legs that keep the separation when one drone runs late."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_common.field import load_field
from agri_common.types import Phase
from agri_formation.config import FormationConfig, MissionConfig
from agri_formation.desync import desync_separation
from agri_formation.errors import FormationConfigError
from agri_formation.fanout import fan_out
from agri_formation.leg_desync import band_min_distance_m, desync_safe_speed_mps, peak_speed_mps
from agri_formation.mission import leg
from agri_formation.routes import echelon_routes, heading_xy, spread_directions
from agri_planner.planner import plan_leader

DT_S = 0.01
SIM_FIELD = Path(__file__).resolve().parents[2] / "agri_planner/config/paper_sim_field.yaml"


def _sampled_late_min_m(a: np.ndarray, b: np.ndarray, speed: float, accel: float, late_s: float) -> float:
    """Closest approach on the sampled leg (at rest before and after it) with one drone up to late_s late."""
    seg = leg(a, b, speed_mps=speed, accel_mps2=accel, dt_s=DT_S, phase=Phase.TRANSIT)
    pad = int(late_s / DT_S) + 1
    pos = np.concatenate([np.repeat(a[:, None], pad, 1), seg.positions_m, np.repeat(b[:, None], pad, 1)], axis=1)
    phase = np.full(pos.shape[1], int(Phase.TRANSIT), np.uint8)
    return desync_separation(pos, phase, DT_S, late_s, step_s=DT_S)[Phase.TRANSIT].distance_m


coord = st.floats(-40.0, 40.0, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(coord, coord, coord, coord), min_size=2, max_size=4), st.integers(0, 150))
def test_the_band_bound_is_below_every_sampled_approach_and_tight_at_equal_time(
    ends: list[tuple[float, float, float, float]], late_steps: int
) -> None:
    late_s = late_steps * DT_S  # whole samples, as the sampled search shifts
    a = np.array([[e[0], e[1], 5.0] for e in ends])
    b = np.array([[e[2], e[3], 5.0] for e in ends])
    dist = float(np.max(np.linalg.norm(b[:, :2] - a[:, :2], axis=1)))
    if dist < 1.0:
        return
    speed, accel = 6.0, 2.0
    delta = peak_speed_mps(dist, speed, accel) * late_s / dist
    bound_eq, bound_late = band_min_distance_m(a, b, np.array([0.0, delta]))
    sampled_late = _sampled_late_min_m(a, b, speed, accel, late_s)
    assert bound_late <= sampled_late + 1e-9
    seg = leg(a, b, speed_mps=speed, accel_mps2=accel, dt_s=DT_S, phase=Phase.TRANSIT)
    i, j = np.triu_indices(a.shape[0], 1)
    sampled_eq = float(np.min(np.linalg.norm(seg.positions_m[i, :, :2] - seg.positions_m[j, :, :2], axis=2)))
    sampled_eq = min(sampled_eq, float(np.min(np.linalg.norm(a[i, :2] - a[j, :2], axis=1))))
    assert bound_eq <= sampled_eq + 1e-9
    assert bound_eq >= sampled_eq - 2.0 * speed * DT_S  # the samples are at most a step apart


def test_a_leg_in_trail_slows_to_what_the_gap_allows_and_one_abreast_does_not() -> None:
    a = np.array([[0.0, 6.0 * k, 5.0] for k in range(3)])  # a line along y, 6 m apart
    trail = desync_safe_speed_mps(a, a + np.array([0.0, 60.0, 0.0]), speed_mps=6.0, accel_mps2=2.0, late_s=1.0,
                                  separation_m=4.0, floor_mps=1.0)
    assert 2.0 / 1.05 <= trail <= 2.0 + 1e-9  # gap 6 m - separation 4 m = 2 m of lateness, in 1 s
    abreast = desync_safe_speed_mps(a, a + np.array([60.0, 0.0, 0.0]), speed_mps=6.0, accel_mps2=2.0, late_s=1.0,
                                    separation_m=4.0, floor_mps=1.0)
    assert abreast == 6.0
    on_time = desync_safe_speed_mps(a, a + np.array([0.0, 60.0, 0.0]), speed_mps=6.0, accel_mps2=2.0, late_s=0.0,
                                    separation_m=4.0, floor_mps=1.0)
    assert on_time == 6.0


def test_an_echelon_route_flies_parallel_legs_that_no_late_drone_can_close() -> None:
    a = np.array([[59.0 + 8.0 * k, -10.0, 5.0] for k in range(5)])  # homes in a line along x
    b = np.array([[0.0, 3.0 + 6.0 * k, 5.0] for k in range(5)])  # the first pass: a line along y
    routes = echelon_routes(a, b, 4.0)
    assert routes
    for r in routes[:5]:
        for p, q in ((a, r), (r, b)):
            d = (q - p)[:, :2]
            moving = np.linalg.norm(d, axis=1) > 1e-6
            u = d[moving] / np.linalg.norm(d[moving], axis=1)[:, None]
            assert np.allclose(np.abs(u @ u[0]), 1.0, atol=1e-9)  # one direction per leg (either sense)
            assert _sampled_late_min_m(p, q, 6.0, 2.0, 1.0) >= 4.0 - 1e-9


def test_spread_directions_keep_every_pair_apart_across_the_lines() -> None:
    pts = np.array([[0.0, 0.0], [0.0, 6.0], [0.0, 12.0]])
    u = spread_directions(pts, 4.0)
    across = np.abs(6.0 * u[:, 0])  # neighbours 6 m apart along y
    assert np.all(across >= 4.0)
    assert np.any(np.abs(u[:, 1]) < 1e-12)  # straight across (along x) is one of them
    assert not np.any(np.abs(u[:, 0]) < 1e-12)  # along the line itself (trail) is not


def test_heading_is_the_formations_direction_of_travel_at_either_end() -> None:
    t = np.arange(300) * DT_S
    pos = np.stack([np.stack([4.0 * t, np.full_like(t, 6.0 * k), np.full_like(t, 5.0)], axis=1) for k in range(3)])
    assert heading_xy(pos, at_end=False) == pytest.approx([1.0, 0.0])
    assert heading_xy(pos, at_end=True) == pytest.approx([1.0, 0.0])
    assert heading_xy(pos[:, :1], at_end=False) is None


def test_negative_tolerance_is_refused() -> None:
    with pytest.raises(FormationConfigError, match="desync_tolerance_s"):
        MissionConfig(desync_tolerance_s=-1.0)
    with pytest.raises(FormationConfigError, match="desync_separation_m"):
        MissionConfig(desync_separation_m=0.0)


@pytest.fixture(scope="module")
def sim_plans() -> tuple[object, object]:
    fld = load_field(SIM_FIELD)
    leader = plan_leader(fld).trajectory
    cfg = FormationConfig(n_drones=5)
    return fan_out(leader, fld, cfg, MissionConfig()), fan_out(leader, fld, cfg, MissionConfig(desync_tolerance_s=1.0))


def test_on_the_paper_field_transit_and_return_keep_the_separation_with_a_drone_a_second_late(
    sim_plans: tuple[object, object],
) -> None:
    off, on = sim_plans
    for plan, expect_kept in ((off, False), (on, True)):
        tr = plan.trajectories  # type: ignore[attr-defined]
        worst = desync_separation(np.stack([t.position_m for t in tr]), tr[0].phase, DT_S, 1.0)
        kept = all(worst[ph].distance_m >= 4.0 - 0.05 for ph in (Phase.TRANSIT, Phase.RETURN))
        assert kept is expect_kept  # without the tolerance the default routes fly in trail
    # the formation part is untouched: the same samples, shifted by the new transit's length
    t_off, t_on = off.trajectories[0], on.trajectories[0]  # type: ignore[attr-defined]
    spray_off, spray_on = t_off.phase == int(Phase.SPRAY), t_on.phase == int(Phase.SPRAY)
    assert np.array_equal(t_off.position_m[spray_off], t_on.position_m[spray_on])

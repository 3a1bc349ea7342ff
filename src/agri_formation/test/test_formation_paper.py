"""The fan-out on the paper's simulation field (150 x 90 m, tree, water tower, pylon)."""

from __future__ import annotations

import numpy as np
import pytest

from agri_common.field import Field, field_from_dict
from agri_common.types import Phase
from agri_formation.checks import TOLERANCE_M, field_region, max_field_excess_m, min_separation_m, violation
from agri_formation.config import FormationConfig
from agri_formation.demo_leader import boustrophedon_leader
from agri_formation.fanout import RESAMPLE_WIDENING_M, FormationPlan, fan_out

PAPER_FIELD = {
    "name": "paper-simulation",
    "keepout_margin_m": 1.0,
    "boundary": [[0, 0], [150, 0], [150, 90], [0, 90]],
    "obstacles": [
        {"name": "tree", "center": [20, 3], "radius_m": 3.0},
        {"name": "water_tower", "center": [60, 57], "radius_m": 7.5},
        {"name": "pylon", "center": [120, 85], "radius_m": 5.0},
    ],
}
PASSES_Y = (15.0, 45.0, 75.0)
OFFSETS = np.array([-12.0, -6.0, 0.0, 6.0, 12.0])


@pytest.fixture(scope="module")
def field() -> Field:
    return field_from_dict(PAPER_FIELD)


@pytest.fixture(scope="module")
def plan(field: Field) -> FormationPlan:
    return fan_out(boustrophedon_leader((0.0, 150.0), PASSES_Y), field)


def _positions(plan: FormationPlan) -> np.ndarray:
    return np.stack([t.position_m for t in plan.trajectories])


def _lane_blocked(field: Field, lane_y: float) -> bool:
    return any(abs(lane_y - ob.center_m[1]) < field.keepout_radius_m(ob) for ob in field.obstacles)


def _lane_far(field: Field, lane_y: float) -> bool:
    """No keep-out (with the tracking buffer) within one lane spacing plus the separation."""
    reach = FormationConfig().tracking_buffer_m + 6.0 + 4.0
    return all(abs(lane_y - ob.center_m[1]) > field.keepout_radius_m(ob) + reach for ob in field.obstacles)


def test_guarantees_hold_at_every_sample(field: Field, plan: FormationPlan) -> None:
    pos = _positions(plan)
    assert np.min(field.clearance_m(pos[..., :2])) >= FormationConfig().tracking_buffer_m - TOLERANCE_M
    assert min_separation_m(pos) >= 4.0 - TOLERANCE_M
    mid = plan.formation_slice
    spraying = plan.trajectories[0].phase[mid] == Phase.SPRAY
    spray_margin_m = field.keepout_margin_m + FormationConfig().tracking_buffer_m  # the default containment
    assert max_field_excess_m(field_region(field, spray_margin_m), pos[:, mid][:, spraying]) <= TOLERANCE_M


def test_blocked_lanes_deform_and_clear_lanes_stay_within_1_mm(field: Field, plan: FormationPlan) -> None:
    mid = plan.formation_slice
    phase = plan.trajectories[0].phase[mid]
    pos = _positions(plan)[:, mid]
    checked_blocked = 0
    for lane_index, y_leader in enumerate(PASSES_Y):
        # Samples of this pass: spraying with the leader on this lane.
        # (the formation's mean lateral position is within 8 m of the pass; passes are 30 m apart)
        on_pass = (phase == Phase.SPRAY) & (np.abs(pos[:, :, 1].mean(axis=0) - y_leader) < 8.0)
        assert np.any(on_pass), f"pass {lane_index} not found"
        for i, off in enumerate(OFFSETS):
            lane_y = y_leader + off
            dev = np.abs(pos[i, on_pass, 1] - lane_y)
            if _lane_blocked(field, lane_y):
                assert dev.max() > 1.0, f"drone {i} on lane y={lane_y} should detour"
                checked_blocked += 1
            elif _lane_far(field, lane_y):
                assert dev.max() <= 1e-3, f"drone {i} on clear lane y={lane_y} left it by {dev.max():.4f} m"
    assert checked_blocked == 6  # tree: 1 lane, water tower: 3 lanes, pylon: 2 lanes
    # The tracking buffer leaves no room for a detour between a keep-out and the field edge
    # (tree, pylon), so those detours go inwards and push the next lanes by up to 4.25 m:
    # only drones 0, 3 and 4 meet a keep-out, but all move.
    assert plan.deformed[0]
    assert plan.deformed[3]
    assert plan.deformed[4]


def test_swaths_abut_on_straight_passes(plan: FormationPlan) -> None:
    mid = plan.formation_slice
    pos = _positions(plan)[:, mid]
    straight = (plan.trajectories[0].phase[mid] == Phase.SPRAY) & ~np.any(plan.detour_samples[:, mid], axis=0)
    assert straight.sum() > 1000
    gaps = np.diff(pos[:, straight, 1], axis=0)
    np.testing.assert_allclose(gaps, 6.0, atol=1e-3)  # 2 x spray radius: the swaths abut


def test_section_control_switches_detours_off(plan: FormationPlan) -> None:
    # The water tower crosses three lanes: the drones that detour round it switch their
    # spray off where a neighbour's swath already covers the ground. (A drone that is
    # only pushed a little by a neighbour's detour may keep spraying all along.)
    mid = plan.formation_slice
    tower_detours = [i for i in (3, 4) if np.any(plan.detour_samples[i])]
    assert tower_detours == [3, 4]
    for i in tower_detours:
        tr = plan.trajectories[i]
        det = plan.detour_samples[i, mid] & (tr.phase[mid] == Phase.SPRAY)
        assert not np.all(tr.spray[mid][det]), f"drone {i} sprays all of its detour round the tower"


def test_mission_wrap_phases_and_time(plan: FormationPlan) -> None:
    cfg = FormationConfig()
    t0 = plan.trajectories[0].t_s
    assert np.allclose(np.diff(t0)[:-1], cfg.dt_s)
    for tr in plan.trajectories:
        np.testing.assert_array_equal(tr.t_s, t0)
        assert tr.phase[0] == Phase.TAKEOFF
        assert tr.position_m[0, 2] == 0.0
        assert tr.phase[-1] == Phase.LANDING
        assert tr.position_m[-1, 2] == pytest.approx(0.0)
        np.testing.assert_allclose(tr.position_m[0, :2], tr.position_m[-1, :2], atol=1e-9)
        assert tr.position_m[0, 1] == pytest.approx(-10.0)
        order = [Phase.TAKEOFF, Phase.TRANSIT, Phase.SPRAY, Phase.TURN, Phase.RETURN, Phase.LANDING]
        seen = [Phase(p) for p in tr.phase[np.flatnonzero(np.diff(tr.phase.astype(int)) != 0) + 1]]
        assert [p for p in order if p in seen or p == Phase.TAKEOFF] == order
        assert not np.any(tr.spray[tr.phase != Phase.SPRAY])
        speed = np.linalg.norm(tr.velocity_mps, axis=1)
        assert speed.max() <= cfg.max_speed_mps * 1.01
        # The time law keeps detours within the budget (up to the finite-difference error of
        # the smooth blends; no spikes at a blend's joints).
        assert np.linalg.norm(tr.acceleration_mps2, axis=1).max() <= 1.02 * cfg.max_accel_mps2


def _planned(field: Field, plan: FormationPlan) -> tuple[float, float]:
    from agri_common.coverage import SprayTrack, coverage_counts, coverage_stats, make_grid

    grid = make_grid(field)
    stats = coverage_stats(grid, coverage_counts(grid, [SprayTrack(t.drone_id, t.position_m, t.spray)
                                                        for t in plan.trajectories]))
    return stats.over_spray_m2, stats.under_spray_m2


def test_section_control_halves_the_double_spraying_of_the_detours(field: Field, plan: FormationPlan) -> None:
    leader = boustrophedon_leader((0.0, 150.0), PASSES_Y)
    always_on = fan_out(leader, field, FormationConfig(section_control=False))
    over_on, under_on = _planned(field, always_on)
    over, under = _planned(field, plan)
    assert over < 0.5 * over_on
    assert over + under < over_on + under_on  # the search lowers what is mis-sprayed in all
    # Without detours there is nothing to switch off: an open field is covered exactly once.
    open_field = field_from_dict({**PAPER_FIELD, "obstacles": []})
    assert _planned(open_field, fan_out(leader, open_field)) == (0.0, 0.0)


@pytest.mark.parametrize("buffer_m", [0.0, 0.6])
def test_detours_keep_the_tracking_buffer(field: Field, buffer_m: float) -> None:
    plan = fan_out(boustrophedon_leader((0.0, 150.0), PASSES_Y), field, FormationConfig(tracking_buffer_m=buffer_m))
    clr = float(np.min(field.clearance_m(_positions(plan)[..., :2])))
    assert clr >= buffer_m - TOLERANCE_M
    assert clr < buffer_m + 0.05  # the detours hug the buffered keep-out, not a wider one


def test_a_path_inside_the_tracking_buffer_is_a_violation(field: Field) -> None:
    tree = field.obstacles[0]
    r = field.keepout_radius_m(tree)
    at = np.array([[[tree.center_m[0], tree.center_m[1] + r + 0.1, 5.0]]])  # 0.1 m outside R0 + margin
    assert violation(field, at, 4.0) is None
    why = violation(field, at, 4.0, clearance_min_m=0.25)
    assert why is not None
    assert "tracking buffer" in why


def test_detouring_drones_outrun_the_cruise_within_the_speed_limit(field: Field, plan: FormationPlan) -> None:
    cfg = FormationConfig()
    mid = plan.formation_slice
    for tr in plan.trajectories:
        assert np.linalg.norm(tr.velocity_mps[mid], axis=1).max() <= cfg.max_speed_mps * 1.01
    # A long detour is flown faster than the leader's 4 m/s cruise rather than slowing the
    # formation: with clear lanes priced high, drones 3 and 4 go 14.75 m over the water tower.
    long = fan_out(boustrophedon_leader((0.0, 150.0), PASSES_Y), field, FormationConfig(clear_lane_weight=1000.0))
    fastest_detour = 0.0
    for i, tr in enumerate(long.trajectories):
        speed = np.linalg.norm(tr.velocity_mps[mid], axis=1)
        assert speed.max() <= cfg.max_speed_mps * 1.01
        if np.any(long.detour_samples[i, mid]):
            fastest_detour = max(fastest_detour, float(speed[long.detour_samples[i, mid]].max()))
    assert fastest_detour > 4.5


def test_drones_beside_the_water_tower_hug_it_on_both_sides(plan: FormationPlan) -> None:
    # Pass 2: drone 3 (lane 51) passes below the tower, drone 4 (lane 57) above, and the
    # clear lane 45 gives way by 0.75 m for the separation; nobody detours 14.75 m over it.
    # (The detours are planned RESAMPLE_WIDENING_M beyond the keep-outs and the spacing.)
    mid = plan.formation_slice
    pos = np.stack([t.position_m[mid] for t in plan.trajectories])
    near = (np.abs(pos[2, :, 0] - 60.0) < 1.0) & (np.abs(pos[2, :, 1] - 45.0) < 1.0)
    assert np.any(near)
    wide = RESAMPLE_WIDENING_M
    np.testing.assert_allclose(pos[3, near, 1].min(), 57.0 - 8.75 - wide, atol=1e-3)
    np.testing.assert_allclose(pos[4, near, 1].max(), 57.0 + 8.75 + wide, atol=1e-3)
    assert pos[2, near, 1].min() == pytest.approx(57.0 - 8.75 - 4.0 - 2.0 * wide, abs=1e-3)

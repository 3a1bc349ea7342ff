"""Property tests over random fields: every published sample meets the guarantees, or the plan is refused."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from agri_common.field import Field, field_from_dict
from agri_common.types import Phase
from agri_formation.checks import TOLERANCE_M, field_region, max_field_excess_m, min_separation_m
from agri_formation.config import FormationConfig, OffsetFrame
from agri_formation.demo_leader import boustrophedon_leader
from agri_formation.errors import FormationError
from agri_formation.fanout import fan_out

N_DRONES = 3
SPACING_M = 6.0


@st.composite
def fields(draw: st.DrawFn) -> Field:
    length = draw(st.floats(40.0, 90.0))
    n_passes = draw(st.integers(1, 2))
    height = n_passes * N_DRONES * SPACING_M
    obstacles = [
        {"name": f"ob{k}", "center": [draw(st.floats(8.0, length - 8.0)), draw(st.floats(0.0, height))],
         "radius_m": draw(st.floats(0.5, 4.0))}
        for k in range(draw(st.integers(0, 3)))
    ]
    return field_from_dict({"name": "random", "boundary": [[0, 0], [length, 0], [length, height], [0, height]],
                            "obstacles": obstacles, "keepout_margin_m": draw(st.sampled_from([0.5, 1.0]))})


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(fields(), st.sampled_from(list(OffsetFrame)))
def test_every_sample_is_clear_separated_and_in_the_field(field: Field, frame: OffsetFrame) -> None:
    minx, miny, maxx, maxy = field.bounds_m
    swath = N_DRONES * SPACING_M
    lanes = tuple(miny + swath * (k + 0.5) for k in range(round((maxy - miny) / swath)))
    leader = boustrophedon_leader((minx, maxx), lanes)
    if np.any(field.clearance_m(leader.position_m[:, :2]) < 0.0):
        return  # the planner keeps the leader clear; such a leader is not a valid input
    cfg = FormationConfig(n_drones=N_DRONES, spacing_m=SPACING_M, frame=frame)
    try:
        plan = fan_out(leader, field, cfg)
    except FormationError as exc:
        reason = str(exc)
        plan = None
    if plan is None:
        assert "plan" in reason or "route" in reason or "homes" in reason  # a refusal names its reason
        return
    pos = np.stack([t.position_m for t in plan.trajectories])
    if field.obstacles:
        assert np.min(field.clearance_m(pos[..., :2])) >= cfg.tracking_buffer_m - TOLERANCE_M
    assert min_separation_m(pos) >= cfg.min_separation_m - TOLERANCE_M
    mid = pos[:, plan.formation_slice]
    spraying = plan.trajectories[0].phase[plan.formation_slice] == Phase.SPRAY
    spray_margin_m = (
        field.keepout_margin_m + cfg.tracking_buffer_m if cfg.field_margin_m is None else cfg.field_margin_m
    )
    assert max_field_excess_m(field_region(field, spray_margin_m), mid[:, spraying]) <= TOLERANCE_M
    assert max_field_excess_m(field_region(field, cfg.turn_margin_m), mid) <= TOLERANCE_M
    for tr in plan.trajectories:
        np.testing.assert_array_equal(tr.t_s, plan.trajectories[0].t_s)
        assert np.linalg.norm(tr.velocity_mps, axis=1).max() <= cfg.max_speed_mps * 1.01

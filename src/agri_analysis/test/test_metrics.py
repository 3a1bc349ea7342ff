"""Report metrics against hand-computed cases: one straight pass, two overlapping
passes, a gap between passes, a detour around an obstacle, a drone that stops
spraying, tracking error with excluded phases, separation while airborne."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import box

from agri_analysis.metrics import (
    keepout_entries,
    min_keepout_clearance_m,
    min_separation,
    operation_interval_s,
    sample_positions,
    tracking_error,
)
from agri_analysis.mission_data import DroneSeries, MissionData, ReferenceSegment
from agri_analysis.report import build_report
from agri_common.field import Field, Obstacle
from agri_common.fleet_clock import FleetClock
from agri_common.trajectory import Trajectory
from agri_common.types import Phase

R = 3.0
CAP = math.pi * R * R  # the two half-disc caps of one capsule (m^2)
TOL_M2 = 1.5  # raster error at 0.1 m over these perimeters


def line(x0: float, x1: float, y: float, n: int = 201) -> np.ndarray:
    xs = np.linspace(x0, x1, n)
    return np.stack([xs, np.full(n, y), np.full(n, 5.0)], axis=1)


def series(drone_id: int, xyz: np.ndarray, spraying: np.ndarray | bool = True, t0: float = 0.0,
           landed: np.ndarray | None = None) -> DroneSeries:
    n = len(xyz)
    return DroneSeries(
        drone_id=drone_id, t_s=t0 + 0.1 * np.arange(n), step=np.arange(n), position_m=np.asarray(xyz, float),
        spraying=np.broadcast_to(np.asarray(spraying, bool), (n,)).copy(),
        landed=np.zeros(n, bool) if landed is None else landed,
    )


def mission(fld: Field, drones: list[DroneSeries]) -> MissionData:
    return MissionData(Path("synthetic"), fld, tuple(drones), tuple(() for _ in drones), ())


def test_one_straight_pass() -> None:
    fld = Field(box(0, 0, 30, 10))
    r = build_report(mission(fld, [series(0, line(5, 25, 5))])).report
    covered = 20 * 2 * R + CAP
    assert r.over_spray_m2 == pytest.approx(0.0)
    assert r.under_spray_m2 == pytest.approx(300 - covered, abs=TOL_M2)
    assert r.under_spray_pct == pytest.approx(100 * (300 - covered) / 300, abs=100 * TOL_M2 / 300)
    assert r.spray_outside_m2 == pytest.approx(0.0)


def test_two_overlapping_passes() -> None:
    fld = Field(box(0, 0, 30, 12))
    d = 3.0  # pass spacing; capsules overlap by a 3 m strip plus two half lenses
    lens = 2 * R * R * math.acos(d / (2 * R)) - (d / 2) * math.sqrt(4 * R * R - d * d)
    overlap = 20 * (2 * R - d) + lens
    r = build_report(mission(fld, [series(0, line(5, 25, 4)), series(1, line(5, 25, 7))])).report
    assert r.over_spray_m2 == pytest.approx(overlap, abs=TOL_M2)
    union = 2 * (20 * 2 * R + CAP) - overlap
    assert r.under_spray_m2 == pytest.approx(360 - union, abs=TOL_M2)


def test_same_drone_twice_is_over_spray() -> None:
    fld = Field(box(0, 0, 30, 12))
    there, back = line(5, 25, 4), line(25, 5, 4)
    xyz = np.concatenate([there, back])
    spray = np.concatenate([np.ones(len(there), bool), np.zeros(1, bool), np.ones(len(back) - 1, bool)])
    r = build_report(mission(fld, [series(0, xyz, spray)])).report
    assert r.over_spray_m2 == pytest.approx(20 * 2 * R + CAP, abs=TOL_M2)


def test_gap_between_two_passes() -> None:
    fld = Field(box(0, 0, 30, 13))
    r = build_report(mission(fld, [series(0, line(5, 25, 3)), series(1, line(5, 25, 10))])).report
    assert r.over_spray_m2 == pytest.approx(0.0)
    union = 2 * (20 * 2 * R + CAP)
    assert r.under_spray_m2 == pytest.approx(390 - union, abs=TOL_M2)
    # the 1 m strip between the swaths is unsprayed; a 3.6 m spray covers it twice
    for radius, want in ((3.0, 0), (3.6, 2)):
        data = build_report(mission(fld, [series(0, line(5, 25, 3)), series(1, line(5, 25, 10))]), radius)
        xs, ys = data.grid.centers()
        assert data.counts[np.searchsorted(ys, 6.5), np.searchsorted(xs, 15.0)] == want


def test_detour_around_an_obstacle() -> None:
    ob = Obstacle("pole", (15.0, 5.0), 1.0)
    fld = Field(box(0, 0, 30, 10), (ob,), keepout_margin_m=1.0)
    ang = np.linspace(math.pi, 0, 181)
    arc = np.stack([15 + 3 * np.cos(ang), 5 + 3 * np.sin(ang), np.full(ang.size, 5.0)], axis=1)
    detour = np.concatenate([line(0, 12, 5, 121)[:-1], arc, line(18, 30, 5, 121)[1:]])
    d = series(0, detour, False)
    assert keepout_entries(fld, d) == 0
    assert min_keepout_clearance_m(fld, d) == pytest.approx(3.0 - 2.0, abs=1e-9)
    straight = series(1, line(0, 30, 5, 301), False)
    assert keepout_entries(fld, straight) == 1
    assert min_keepout_clearance_m(fld, straight) == pytest.approx(-2.0, abs=1e-9)
    back_and_forth = series(2, np.concatenate([line(0, 30, 5, 301), line(30, 0, 5, 301)]), False)
    assert keepout_entries(fld, back_and_forth) == 2
    r = build_report(mission(fld, [d])).report
    assert r.keepout_entries == 0
    assert r.min_obstacle_clearance_m == pytest.approx(2.0, abs=1e-9)


def test_obstacle_cells_are_not_under_sprayed() -> None:
    ob = Obstacle("pole", (15.0, 5.0), 1.0)
    bare = build_report(mission(Field(box(0, 0, 30, 10)), [series(0, line(0, 1, 40, 2), False)])).report
    with_pole = build_report(mission(Field(box(0, 0, 30, 10), (ob,)), [series(0, line(0, 1, 40, 2), False)])).report
    assert bare.under_spray_m2 == pytest.approx(300, abs=0.5)
    assert bare.under_spray_m2 - with_pole.under_spray_m2 == pytest.approx(math.pi, abs=0.3)
    assert with_pole.under_spray_pct == pytest.approx(100 * with_pole.under_spray_m2 / 300)


def test_a_drone_that_stops_spraying() -> None:
    fld = Field(box(0, 0, 30, 10))
    xyz = line(5, 25, 5)
    spray = xyz[:, 0] <= 15.0
    r = build_report(mission(fld, [series(0, xyz, spray)])).report
    covered = 10 * 2 * R + CAP
    assert r.under_spray_m2 == pytest.approx(300 - covered, abs=TOL_M2)
    assert r.over_spray_m2 == pytest.approx(0.0)


def test_spray_outside_the_field() -> None:
    fld = Field(box(0, 0, 30, 10))
    r = build_report(mission(fld, [series(0, line(5, 25, 0))])).report
    assert r.spray_outside_m2 == pytest.approx((20 * 2 * R + CAP) / 2, abs=TOL_M2)
    assert r.drones[0].spray_outside_samples == 0  # on the boundary line, not outside it
    r2 = build_report(mission(fld, [series(0, line(5, 25, -1))])).report
    assert r2.drones[0].spray_outside_samples == 201


def _reference(n: int, phase: list[Phase]) -> Trajectory:
    t = 0.1 * np.arange(n)
    pos = np.stack([t, np.zeros(n), np.full(n, 5.0)], axis=1)
    z = np.zeros((n, 3))
    return Trajectory(t, pos, z, z, np.zeros(n), np.zeros(n), np.zeros(n, bool), np.array(phase, np.uint8), 0)


def test_tracking_error_excludes_takeoff_and_landing() -> None:
    n = 100
    phases = [Phase.TAKEOFF] * 20 + [Phase.SPRAY] * 60 + [Phase.LANDING] * 20
    ref = _reference(n, phases)
    t0 = 2.0
    t = t0 + 0.1 * np.arange(n)
    offset = np.where(np.array(phases) == Phase.SPRAY, 0.5, 4.0)
    pos = ref.position_m + np.stack([np.zeros(n), offset, np.zeros(n)], axis=1)
    d = DroneSeries(0, t, np.arange(n), pos, np.zeros(n, bool), np.zeros(n, bool))
    e = tracking_error(d, (ReferenceSegment(ref, t0),))
    assert e.max_m == pytest.approx(0.5)
    assert e.rms_m == pytest.approx(0.5)
    assert int(np.count_nonzero(e.valid)) == 60
    late = tracking_error(d, (ReferenceSegment(ref, t0 + 0.05),))  # reference half a step later
    assert late.error_m[50] == pytest.approx(math.hypot(0.5, 0.05))
    assert int(np.count_nonzero(late.valid)) == 60
    assert not late.valid[20]
    assert late.valid[80]


def test_tracking_error_and_operation_time_follow_the_fleet_hold_clock() -> None:
    n = 400  # 40 s of reference: 1 m/s east
    ref = _reference(n, [Phase.SPRAY] * n)
    clock = FleetClock((10.0, 20.0), (True, False), ramp_s=3.0)  # a 10 s fleet hold
    t = 0.1 * np.arange(n + 100)  # the drone flew the held clock: 10 s more
    tau = clock.reference_times_s(t, 0.0)
    pos = np.stack([np.minimum(tau, ref.duration_s), np.zeros(t.size), np.full(t.size, 5.0)], axis=1)
    d = DroneSeries(0, t, np.arange(t.size), pos, np.zeros(t.size, bool), np.zeros(t.size, bool))
    held = tracking_error(d, (ReferenceSegment(ref, 0.0, clock),))
    assert held.max_m == pytest.approx(0.0, abs=1e-9)
    assert tracking_error(d, (ReferenceSegment(ref, 0.0),)).max_m > 9.0  # read on the plan's clock
    start, end = operation_interval_s(d, (ReferenceSegment(ref, 0.0, clock),))
    assert end - start == pytest.approx(ref.duration_s + 10.0)


def test_tracking_error_before_any_reference_is_excluded() -> None:
    ref = _reference(10, [Phase.SPRAY] * 10)
    d = DroneSeries(0, np.arange(5.0), np.arange(5), np.zeros((5, 3)), np.zeros(5, bool), np.zeros(5, bool))
    e = tracking_error(d, (ReferenceSegment(ref, 100.0),))
    assert not np.any(e.valid)
    assert math.isnan(e.max_m)


def test_separation_only_counts_airborne_shared_times() -> None:
    a = series(0, line(0, 10, 5, 11), False)
    b_pos = line(0, 10, 9, 11)
    b_pos[3, 1] = 5.5  # 0.5 m from drone 0 at t = 0.3, but drone 1 is landed then
    landed = np.zeros(11, bool)
    landed[3] = True
    b = series(1, b_pos, False, landed=landed)
    s = min_separation((a, b))
    assert s.min_m == pytest.approx(4.0)
    assert (s.drone_a, s.drone_b) == (0, 1)
    shifted = series(2, line(0, 10, 5.1, 11), False, t0=0.05)  # its own clock (a MAVLink bridge's)
    s2 = min_separation((a, shifted))
    # interpolated between its states around drone 0's times: 0.05 s behind at 10 m/s, 0.1 m aside
    assert s2.min_m == pytest.approx(math.hypot(0.5, 0.1))
    assert (s2.drone_a, s2.drone_b) == (0, 2)
    gappy = series(3, line(0, 10, 5.2, 11), False)
    gappy = DroneSeries(3, 0.013 + gappy.t_s * 10.0, gappy.step, gappy.position_m, gappy.spraying, gappy.landed)
    assert math.isinf(min_separation((a, gappy)).min_m)  # 1 s between its states, none shared: not interpolated


@settings(max_examples=50, deadline=None)
@given(offset_s=st.floats(0.0, 0.099), speed=st.floats(0.1, 8.0), gap_m=st.floats(0.5, 20.0))
def test_separation_of_two_parallel_drones_on_different_clocks(offset_s: float, speed: float, gap_m: float) -> None:
    """Two drones flying side by side at the same speed, ``gap_m`` apart, stamped on clocks offset
    by ``offset_s``: the separation is the gap, exactly (linear motion interpolates exactly)."""
    t = np.arange(0.0, 5.0, 0.1)
    pa = np.column_stack([speed * t, np.zeros_like(t), np.full_like(t, 5.0)])
    tb = t + offset_s
    pb = np.column_stack([speed * tb, np.full_like(t, gap_m), np.full_like(t, 5.0)])
    off = np.zeros(t.size, bool)
    a = DroneSeries(0, t, np.arange(t.size), pa, off, off)
    b = DroneSeries(1, tb, np.arange(t.size), pb, off, off)
    assert min_separation((a, b)).min_m == pytest.approx(gap_m, abs=1e-9)


def test_operation_time_ends_at_landing() -> None:
    ref = _reference(100, [Phase.SPRAY] * 100)
    landed = np.zeros(50, bool)
    landed[40:] = True
    d = series(0, line(0, 5, 5, 50), False, t0=1.0, landed=landed)
    assert operation_interval_s(d, (ReferenceSegment(ref, 1.0),)) == pytest.approx((1.0, 1.0 + 3.9))
    d2 = series(0, line(0, 5, 5, 200), False, t0=1.0)
    assert operation_interval_s(d2, (ReferenceSegment(ref, 1.0),)) == pytest.approx((1.0, 1.0 + ref.duration_s))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1.0, 12.0, allow_nan=False), min_size=1, max_size=30))
def test_sample_positions_matches_trajectory_sample(times: list[float]) -> None:
    ref = _reference(100, [Phase.SPRAY] * 50 + [Phase.TURN] * 50)
    t = np.array(times)
    pos, phase, in_range = sample_positions(ref, t)
    for k, tk in enumerate(times):
        s = ref.sample(tk)
        if 0 <= tk <= ref.duration_s:
            assert in_range[k]
            np.testing.assert_allclose(pos[k], s.position_m, atol=1e-9)
            assert phase[k] == s.phase
        else:
            assert not in_range[k]

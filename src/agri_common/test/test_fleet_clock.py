"""The fleet's reference clock through holds: ramps, lost time, warped reference points."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_common.fleet_clock import (
    DEFAULT_RAMP_S,
    REWIND_RATE,
    SPRAY_MIN_RATE,
    FleetClock,
    FleetClockError,
    rewind_duration_s,
)
from agri_common.types import Phase, ReferencePoint


def test_no_hold_is_the_identity_clock() -> None:
    c = FleetClock()
    assert not c.holding
    for t in (-5.0, 0.0, 12.5):
        assert c.rate(t) == 1.0
        assert c.lost_s(t) == 0.0
        assert c.reference_time_s(t, 2.0) == t - 2.0
    ref = ReferencePoint(position_m=np.ones(3), velocity_mps=np.array([4.0, 0.0, 0.0]), spray=True)
    assert c.warp(ref, 3.0) is ref


def test_a_hold_stops_the_reference_and_a_resume_gives_back_full_speed() -> None:
    c = FleetClock((10.0, 20.0), (True, False))
    ramp = DEFAULT_RAMP_S
    assert c.rate(10.0) == 1.0
    assert c.rate(10.0 + ramp / 2) == pytest.approx(0.5)
    assert c.rate(10.0 + ramp) == 0.0
    # the stop ramp flies half its duration of reference; the rest of the hold is lost whole
    assert c.reference_time_s(10.0 + ramp, 0.0) == pytest.approx(10.0 + ramp / 2)
    assert c.reference_time_s(19.0, 0.0) == pytest.approx(10.0 + ramp / 2)
    assert c.held_at(19.0)
    assert c.held_at(20.0 + ramp / 2)
    assert not c.held_at(20.0 + ramp)
    assert c.rate(20.0 + ramp) == 1.0
    # symmetric ramps: what is lost is exactly the time between hold and resume
    assert c.lost_s(40.0) == pytest.approx(10.0)
    assert c.reference_time_s(40.0, 0.0) == pytest.approx(30.0)
    assert not c.holding


def test_a_reference_started_during_a_hold_loses_only_what_follows_its_start() -> None:
    c = FleetClock((10.0,), (True,))
    assert c.holding
    assert c.reference_time_s(100.0, 50.0) == pytest.approx(0.0)
    assert c.reference_time_s(8.0, 5.0) == pytest.approx(3.0)


def test_repeated_events_change_nothing_and_a_resume_mid_ramp_starts_from_the_current_rate() -> None:
    one = FleetClock((10.0,), (True,))
    twice = FleetClock((10.0, 11.0), (True, True))
    for t in (10.5, 12.0, 30.0):
        assert twice.lost_s(t) == pytest.approx(one.lost_s(t))
    c = FleetClock((10.0, 11.5), (True, False))  # resumed at rate 0.5
    assert c.rate(11.5) == pytest.approx(0.5)
    assert c.rate(11.5 + DEFAULT_RAMP_S / 2) == pytest.approx(1.0)  # half a rate to regain: half a ramp


def test_warp_scales_the_feed_forward_and_shuts_the_valve_near_a_standstill() -> None:
    c = FleetClock((0.0,), (True,))
    ref = ReferencePoint(position_m=np.array([1.0, 2.0, 5.0]), velocity_mps=np.array([4.0, 0.0, 0.0]),
                         acceleration_mps2=np.array([0.0, 1.0, 0.0]), yaw_rate_radps=0.2, spray=True,
                         phase=Phase.SPRAY)
    t = DEFAULT_RAMP_S / 2
    w = c.warp(ref, t)
    assert np.allclose(w.position_m, ref.position_m)
    assert np.allclose(w.velocity_mps, [2.0, 0.0, 0.0])
    # r^2 a + r' v with r = 0.5, r' = -1.5 / ramp
    assert np.allclose(w.acceleration_mps2, [-1.5 / DEFAULT_RAMP_S * 4.0, 0.25, 0.0])
    assert w.yaw_rate_radps == pytest.approx(0.1)
    assert w.spray
    stopped = c.warp(ref, 2 * DEFAULT_RAMP_S)
    assert not stopped.spray
    assert np.allclose(stopped.velocity_mps, 0.0)
    assert SPRAY_MIN_RATE > 0.0


def test_bad_histories_are_refused() -> None:
    with pytest.raises(FleetClockError, match="time order"):
        FleetClock((5.0, 1.0), (True, False))
    with pytest.raises(FleetClockError, match="flags"):
        FleetClock((5.0,), ())
    with pytest.raises(FleetClockError, match="ramp_s"):
        FleetClock((), (), ramp_s=0.0)
    with pytest.raises(FleetClockError, match="finite"):
        FleetClock((float("nan"),), (True,))


def test_shifted_is_the_same_clock_in_another_time_base() -> None:
    c = FleetClock((10.0, 14.0), (True, False))
    s = c.shifted(100.0)
    for t in np.linspace(0.0, 30.0, 61):
        assert s.lost_s(t + 100.0) == pytest.approx(c.lost_s(t))


@st.composite
def histories(draw: st.DrawFn) -> FleetClock:
    gaps = draw(st.lists(st.floats(0.0, 20.0), min_size=0, max_size=8))
    t0 = draw(st.floats(-50.0, 50.0))
    instants = tuple(float(v) for v in t0 + np.cumsum(gaps)) if gaps else ()
    holds = tuple(draw(st.lists(st.booleans(), min_size=len(instants), max_size=len(instants))))
    return FleetClock(instants, holds, ramp_s=draw(st.floats(0.1, 10.0)))


@settings(max_examples=200, deadline=None)
@given(histories(), st.floats(-100.0, 300.0), st.floats(0.0, 50.0))
def test_the_reference_time_never_runs_backwards_or_faster_than_real_time(
    c: FleetClock, t_s: float, dt_s: float
) -> None:
    r = c.rate(t_s)
    assert 0.0 <= r <= 1.0
    a, b = c.reference_time_s(t_s, -100.0), c.reference_time_s(t_s + dt_s, -100.0)
    assert -1e-9 <= b - a <= dt_s + 1e-9
    # the lost time is the integral of 1 - rate (trapezoid check on a fine grid)
    ts = np.linspace(t_s, t_s + dt_s, 2001)
    rates = np.array([c.rate(float(t)) for t in ts])
    lost = float(np.sum((1.0 - 0.5 * (rates[1:] + rates[:-1])) * np.diff(ts)))
    assert c.lost_s(t_s + dt_s) - c.lost_s(t_s) == pytest.approx(lost, abs=2e-3 * max(dt_s, 1.0))


@settings(max_examples=200, deadline=None)
@given(histories(), st.floats(-100.0, 300.0))
def test_the_rate_is_continuous_and_its_derivative_is_bounded(c: FleetClock, t_s: float) -> None:
    eps = 1e-6
    assert abs(c.rate(t_s + eps) - c.rate(t_s)) <= 1.5 / c.ramp_s * eps + 1e-9
    assert abs(c.rate_dot(t_s)) <= 1.5 / c.ramp_s + 1e-9


def test_a_rewind_runs_the_stopped_reference_back_smoothly_and_stays_stopped() -> None:
    ramp = DEFAULT_RAMP_S
    c = FleetClock((10.0, 20.0, 40.0), (True, True, False), ramp_s=ramp, rewinds_s=(0.0, 4.0, 0.0))
    d = rewind_duration_s(4.0, ramp)
    assert d == pytest.approx(max(ramp, math.sqrt(16.0 * ramp), 4.0 / REWIND_RATE))
    stopped_tau = 10.0 + ramp / 2
    assert c.reference_time_s(20.0, 0.0) == pytest.approx(stopped_tau)
    assert c.rate(20.0 + d / 2) < 0.0  # flying back along the path
    assert c.reference_time_s(20.0 + d / 2, 0.0) == pytest.approx(stopped_tau - 2.0)
    assert c.reference_time_s(20.0 + d, 0.0) == pytest.approx(stopped_tau - 4.0)
    assert c.rate(20.0 + d) == 0.0
    assert c.stopped_at(20.0 + d)
    assert not c.stopped_at(20.0 + d / 2)
    assert c.reference_time_s(39.0, 0.0) == pytest.approx(stopped_tau - 4.0)
    assert c.lost_s(60.0) == pytest.approx(30.0 + 4.0)  # the hold, and the 4 s flown twice
    assert c.hold_count == 1
    ts = np.linspace(19.0, 21.0 + d, 4001)
    taus = np.array([c.reference_time_s(float(t), 0.0) for t in ts])
    assert np.max(np.abs(np.diff(taus))) < 1e-2  # continuous
    peak = max(abs(c.rate_dot(float(t))) for t in ts)
    assert peak <= 1.5 / ramp + 1e-9  # no harder than a stop
    ref = ReferencePoint(position_m=np.zeros(3), velocity_mps=np.array([4.0, 0.0, 0.0]), spray=True)
    back = c.warp(ref, 20.0 + d / 2)
    assert back.velocity_mps[0] < 0.0
    assert not back.spray


def test_a_rewind_needs_a_stopped_fleet() -> None:
    with pytest.raises(FleetClockError, match="stopped"):
        FleetClock((10.0, 11.0), (True, True), rewinds_s=(0.0, 2.0))  # still slowing down
    with pytest.raises(FleetClockError, match="stopped"):
        FleetClock((10.0,), (True,), rewinds_s=(2.0,))  # flying
    with pytest.raises(FleetClockError, match="rewinds_s"):
        FleetClock((10.0,), (True,), rewinds_s=(1.0, 2.0))

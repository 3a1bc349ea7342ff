"""TIMESYNC latency estimate and the setpoint lead it gives."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_mavlink_bridge.latency import LatencyEstimator, setpoint_lead_s


def test_no_reply_yet_means_no_lead() -> None:
    est = LatencyEstimator()
    assert math.isnan(est.rtt_s)
    assert est.one_way_s == 0.0
    assert setpoint_lead_s(-1.0, est) == 0.0


def test_reply_gives_half_the_round_trip() -> None:
    est = LatencyEstimator()
    ts1 = est.request(10.0)
    assert est.on_reply(ts1, 10.030)
    assert est.rtt_s == pytest.approx(0.030)
    assert setpoint_lead_s(-1.0, est) == pytest.approx(0.015)
    assert setpoint_lead_s(0.004, est) == 0.004  # a configured lead wins


def test_unknown_duplicate_and_stale_replies_are_ignored() -> None:
    est = LatencyEstimator()
    ts1 = est.request(1.0)
    assert not est.on_reply(ts1 + 1, 1.01)  # answers no request of ours
    assert est.on_reply(ts1, 1.01)
    assert not est.on_reply(ts1, 1.02)  # the same reply twice
    late = est.request(2.0)
    assert not est.on_reply(late, 5.0)  # 3 s: stale
    assert est.replies == 1
    assert est.ignored == 3


@given(st.lists(st.floats(0.0, 1.0), min_size=1, max_size=40))
@settings(max_examples=50, deadline=None)
def test_the_estimate_is_the_median_of_the_recent_round_trips(rtts: list[float]) -> None:
    est = LatencyEstimator(window=8)
    t = 0.0
    for rtt in rtts:
        ts1 = est.request(t)
        est.on_reply(ts1, t + rtt)
        t += 2.0
    recent = sorted(rtts[-8:])
    lo, hi = recent[(len(recent) - 1) // 2], recent[len(recent) // 2]
    assert lo - 1e-6 <= est.rtt_s <= hi + 1e-6

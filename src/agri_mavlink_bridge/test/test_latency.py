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


@settings(max_examples=60, deadline=None)
@given(offset_s=st.floats(-1e5, 1e5), up_ms=st.lists(st.floats(0.5, 80.0), min_size=4, max_size=16),
       skew_ms=st.floats(0.0, 0.4))
def test_clock_offset_from_the_least_delayed_reply(offset_s: float, up_ms: list[float], skew_ms: float) -> None:
    """Vehicle clock = local + offset. Each exchange: uplink ``u``, downlink ``u + skew`` (nearly
    symmetric at its fastest); the estimate is within half the shortest round trip's asymmetry."""
    est = LatencyEstimator()
    assert math.isnan(est.clock_offset_s)
    assert est.local_time_s(1234, 10.0) is None
    t = 1000.0
    for u in up_ms:
        u_s, d_s = u * 1e-3, (u + skew_ms) * 1e-3
        ts1 = est.request(t)
        tc1_ns = round((t + u_s + offset_s + 1e6) * 1e9)  # + 1e6 s: a vehicle booted long ago
        assert est.on_reply(ts1, t + u_s + d_s, tc1_ns)
        t += 1.0
    assert est.clock_offset_s == pytest.approx(offset_s + 1e6, abs=0.5 * skew_ms * 1e-3 + 2e-6)


def test_time_boot_ms_maps_to_local_time_and_unwraps() -> None:
    est = LatencyEstimator()
    ts1 = est.request(100.0)
    vehicle_at_mid_s = 50.0 * 86400.0 + 100.005  # 50 days since boot: time_boot_ms wrapped once
    assert est.on_reply(ts1, 100.010, round(vehicle_at_mid_s * 1e9))
    boot_ms_now = round((vehicle_at_mid_s + 0.995) * 1e3) % (1 << 32)  # sampled at local 101.0
    local = est.local_time_s(boot_ms_now - 30, 101.040)  # 30 ms earlier, read 40 ms later
    assert local == pytest.approx(100.970, abs=1.5e-3)
    assert est.local_time_s(boot_ms_now - 5000, 101.0) is None  # 5 s old: not trusted
    assert est.local_time_s(boot_ms_now + 5000, 101.0) is None  # from the future: not trusted


def test_a_vehicle_clock_that_slips_resets_the_offset() -> None:
    """A simulated vehicle that falls behind lets its clock slip (SITL does): the stale least-delayed
    reply must not keep the old offset for the rest of the window."""
    est = LatencyEstimator()
    t = 100.0
    for rtt in (0.004, 0.010, 0.012):  # offset 5.0 s, best reply first
        ts1 = est.request(t)
        assert est.on_reply(ts1, t + rtt, round((t + 0.5 * rtt + 5.0) * 1e9))
        t += 1.0
    assert est.clock_offset_s == pytest.approx(5.0, abs=1e-6)
    ts1 = est.request(t)  # the vehicle's clock slipped 0.34 s behind
    assert est.on_reply(ts1, t + 0.020, round((t + 0.010 + 5.0 - 0.34) * 1e9))
    assert est.clock_jumps == 1
    assert est.clock_offset_s == pytest.approx(4.66, abs=1e-6)
    ts1 = est.request(t + 1.0)  # a consistent, slower reply does not count as a jump
    assert est.on_reply(ts1, t + 1.030, round((t + 1.012 + 4.66) * 1e9))
    assert est.clock_jumps == 1
    assert est.clock_offset_s == pytest.approx(4.66, abs=1e-6)

"""The vectorised pipeline against straightforward reference implementations.

The time law, the pass strips, the straight APF legs and the path check were rewritten
for speed (no per-sample searches, no per-leg Python, no shapely overlay per pass); these
tests hold them to the plain formulations they replace (np.interp / np.searchsorted /
np.unwrap / np.gradient, shapely box intersections, the per-leg fixed-step formula,
shapely's point-polygon distance) on the paper fields and on random inputs.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely import affinity
from shapely.geometry import Polygon, box

from agri_common.field import Field, load_field
from agri_common.types import Phase
from agri_planner.apf import ApfConfig, plan_apf_chain, plan_apf_through
from agri_planner.apf_legs import straight_legs
from agri_planner.planner import PlannerConfig, plan_leader
from agri_planner.route import excursions_m, pass_strips, path_within
from agri_planner.timelaw import TimeLawConfig, smooth_path, speed_profile, time_law
from agri_planner.timelaw_numpy import segment_index

CONFIG = Path(__file__).resolve().parents[1] / "config"
PAPER_FIELDS = ["paper_sim_field.yaml", "paper_field_test.yaml", "paper_field_test.geojson"]


def _reference_samples(path: np.ndarray, phase: np.ndarray, cfg: TimeLawConfig) -> dict[str, np.ndarray]:
    """The time law sampled with np.interp and np.searchsorted at every sample (the plain form)."""
    sp = smooth_path(path, phase, cfg)
    v = speed_profile(sp, cfg)
    ds = np.diff(sp.s_m)
    t_nodes = np.concatenate([[0.0], np.cumsum(2.0 * ds / np.maximum(v[:-1] + v[1:], 1e-12))])
    acc_seg = (v[1:] ** 2 - v[:-1] ** 2) / (2.0 * np.maximum(ds, 1e-12))
    t = np.arange(0.0, t_nodes[-1], cfg.dt_s)
    if t_nodes[-1] - t[-1] > 1e-9:
        t = np.append(t, t_nodes[-1])
    i = np.clip(np.searchsorted(t_nodes, t, side="right") - 1, 0, len(ds) - 1)
    tau = t - t_nodes[i]
    a_t = acc_seg[i]
    speed = np.maximum(v[i] + a_t * tau, 0.0)
    s_t = np.minimum(sp.s_m[i] + v[i] * tau + 0.5 * a_t * tau * tau, sp.s_m[i + 1])
    tx = np.interp(s_t, sp.s_m, sp.tangent[:, 0])
    ty = np.interp(s_t, sp.s_m, sp.tangent[:, 1])
    tn = np.hypot(tx, ty)
    tx, ty = tx / tn, ty / tn
    kappa = np.interp(s_t, sp.s_m, sp.curvature_1pm)
    a_n = speed * speed * kappa
    ph = sp.phase[np.clip(np.searchsorted(sp.s_m, s_t, side="right") - 1, 0, len(sp.phase) - 1)]
    return {
        "t": t,
        "xy": np.column_stack([np.interp(s_t, sp.s_m, sp.xy_m[:, 0]), np.interp(s_t, sp.s_m, sp.xy_m[:, 1])]),
        "vel": np.column_stack([speed * tx, speed * ty]),
        "acc": np.column_stack([a_t * tx - a_n * ty, a_t * ty + a_n * tx]),
        "yaw": np.unwrap(np.arctan2(ty, tx)),
        "yaw_rate": speed * kappa,
        "phase": ph,
    }


def _assert_same_samples(path: np.ndarray, phase: np.ndarray, cfg: TimeLawConfig) -> None:
    traj, _ = time_law(path, phase, cfg)
    ref = _reference_samples(path, phase, cfg)
    np.testing.assert_array_equal(traj.t_s, ref["t"])
    np.testing.assert_allclose(traj.position_m[:, :2], ref["xy"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(traj.velocity_mps[:, :2], ref["vel"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(traj.acceleration_mps2[:, :2], ref["acc"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(traj.yaw_rad, ref["yaw"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(traj.yaw_rate_radps, ref["yaw_rate"], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(traj.phase, ref["phase"])


@pytest.mark.parametrize("name", PAPER_FIELDS)
def test_time_law_matches_the_plain_sampling_on_the_paper_fields(name: str) -> None:
    plan = plan_leader(load_field(CONFIG / name))
    phase = np.full(len(plan.path_xy_m) - 1, int(Phase.SPRAY), dtype=np.uint8)
    phase[len(phase) // 3 : len(phase) // 2] = int(Phase.TURN)
    _assert_same_samples(plan.path_xy_m, phase, PlannerConfig().time_law)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(-60, 60), st.floats(-60, 60)), min_size=2, max_size=10),
       st.floats(1.0, 6.0), st.floats(0.5, 3.0), st.sampled_from([0.01, 0.02, 0.05]))
def test_time_law_matches_the_plain_sampling_on_any_polyline(
    pts: list[tuple[float, float]], speed: float, accel: float, dt: float
) -> None:
    path = np.asarray(pts)
    if np.sum(np.hypot(*np.diff(path, axis=0).T)) < 1.0:
        return
    phase = (np.arange(len(path) - 1) % 2 + int(Phase.SPRAY)).astype(np.uint8)
    _assert_same_samples(path, phase, TimeLawConfig(speed_mps=speed, accel_mps2=accel, dt_s=dt))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0, 100), min_size=1, max_size=40), st.lists(st.floats(-5, 105), min_size=1, max_size=60))
def test_segment_index_is_searchsorted(nodes: list[float], samples: list[float]) -> None:
    a, s = np.sort(np.asarray(nodes)), np.sort(np.asarray(samples))
    np.testing.assert_array_equal(segment_index(a, s), np.searchsorted(a, s, side="right") - 1)


def _shapely_strips(poly: Polygon, angle: float, swath: float) -> list[tuple[float, float, float]]:
    """Each pass's strip clipped with a shapely overlay (the plain form)."""
    rot = affinity.rotate(poly, -angle, origin=(0.0, 0.0), use_radians=True)
    s0, c0, s1, c1 = rot.bounds
    n = max(1, math.ceil((c1 - c0 - 0.05) / swath))
    first = c0 + 0.5 * ((c1 - c0) - n * swath) + 0.5 * swath
    out = []
    for c in (first + k * swath for k in range(n)):
        strip = box(s0 - 1.0, c - 0.5 * swath, s1 + 1.0, c + 0.5 * swath).intersection(rot)
        if not strip.is_empty and strip.area > 0:
            out.append((c, strip.bounds[0], strip.bounds[2]))
    return out


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(10.0, 80.0), min_size=3, max_size=12), st.floats(0.0, math.pi), st.floats(5.0, 40.0))
def test_pass_strips_match_the_shapely_overlay(radii: list[float], angle: float, swath: float) -> None:
    th = np.linspace(0.0, 2 * math.pi, len(radii), endpoint=False)
    poly = Polygon(np.column_stack([radii * np.cos(th), radii * np.sin(th)]))  # star-shaped: simple
    got, ref = pass_strips(poly, angle, swath), _shapely_strips(poly, angle, swath)
    assert len(got) == len(ref)
    np.testing.assert_allclose(np.asarray(got), np.asarray(ref), rtol=0, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(-50, 50), st.floats(-50, 50)), min_size=2, max_size=8))
def test_straight_legs_are_the_per_leg_fixed_steps(pts: list[tuple[float, float]]) -> None:
    tg = np.asarray(pts)
    cfg = ApfConfig()
    got, counts, steps = straight_legs(tg[:-1], tg[1:], cfg)
    pieces = np.split(got, np.cumsum(counts)[:-1])
    for k in range(len(tg) - 1):
        a, b = tg[k], tg[k + 1]
        dist = float(np.hypot(*(b - a)))  # libm hypot, as numba (math.hypot rounds its own way)
        n = 0 if dist <= cfg.goal_tolerance_m else min(math.ceil((dist - cfg.goal_tolerance_m) / cfg.delta_m),
                                                         math.floor(dist / cfg.delta_m))
        ref = a + np.arange(1, n + 1)[:, None] * (cfg.delta_m / max(dist, 1e-300) * (b - a))
        if dist - n * cfg.delta_m > 0:
            ref = np.vstack([ref, b])
        assert steps[k] == n
        np.testing.assert_array_equal(pieces[k], ref.reshape(-1, 2))


def test_apf_chain_is_the_joined_legs_around_an_obstacle() -> None:
    tg = np.array([[0.0, 0.0], [15.0, 0.0], [30.0, 0.0], [45.0, 0.0], [45.0, 20.0]])
    obs = np.array([[22.0, 0.5, 3.0]])
    chain = plan_apf_chain(tg, obs)
    legs = plan_apf_through(tg, obs)
    assert chain.reached
    assert all(r.reached for r in legs)
    assert len(legs[1].path_xy_m) > 160  # the obstacle leg was stepped round it
    np.testing.assert_array_equal(chain.path_xy_m, np.concatenate([tg[:1], *(r.path_xy_m[1:] for r in legs)]))
    np.testing.assert_array_equal(chain.leg_index, np.repeat(np.arange(4), [len(r.path_xy_m) - 1 for r in legs]))


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(10.0, 80.0), min_size=3, max_size=10), st.floats(0.5, 30.0),
       st.lists(st.tuples(st.floats(-120, 120), st.floats(-120, 120)), min_size=1, max_size=50))
def test_path_within_is_the_distance_test(
    radii: list[float], margin: float, pts: list[tuple[float, float]]
) -> None:
    th = np.linspace(0.0, 2 * math.pi, len(radii), endpoint=False)
    poly = Polygon(np.column_stack([radii * np.cos(th), radii * np.sin(th)]))
    clockwise = shapely.geometry.polygon.orient(box(0, 0, 9, 5), -1)
    for boundary in (poly, poly.convex_hull, box(-40, -30, 50, 20), clockwise):
        fld = Field(boundary, source="t.yaml")
        xy = np.asarray(pts)
        dist = shapely.distance(boundary, shapely.points(xy))
        if np.any(np.abs(dist - margin - 1e-6) < 1e-9):
            continue  # on the margin to rounding: either answer is right
        assert path_within(fld, xy, margin) == bool(np.all(dist <= margin + 1e-6))
        np.testing.assert_allclose(excursions_m(fld, xy), dist, rtol=0, atol=1e-9)

"""The time law's kernels (refinement, retiming) against their numpy forms."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_formation.kernels import refine_excess_kernel


def _numpy_excess(sigma: np.ndarray, tau_s: np.ndarray, tau_j: np.ndarray, speed: np.ndarray, acc: np.ndarray, *,
                  moving: np.ndarray, max_accel: float, max_speed: float) -> np.ndarray | None:
    ratio = np.maximum(acc / max_accel, speed / max_speed)
    ratio = np.where(moving, ratio, 0.0)
    if np.all(ratio <= 1.0 + 1e-3):
        return None
    idx = np.clip(np.searchsorted(tau_j, tau_s), 0, tau_j.shape[0] - 1)
    peak = np.zeros(tau_s.shape[0])
    np.maximum.at(peak, np.clip(np.searchsorted(tau_s, tau_j), 0, tau_s.shape[0] - 1), ratio)
    near = np.maximum.reduce([ratio[idx], ratio[np.maximum(idx - 1, 0)], peak, np.concatenate([peak[1:], [0.0]])])
    out: np.ndarray = np.where(near > 1.0 + 1e-3, sigma * near * 1.03 - sigma, 0.0)
    return out


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(3, 80), st.integers(3, 200), st.floats(0.0, 1.0))
def test_refine_excess_kernel_is_the_numpy_form(seed: int, n_lead: int, n_new: int, p_moving: float) -> None:
    rng = np.random.default_rng(seed)
    tau_s = np.cumsum(rng.uniform(0.001, 0.02, n_lead))
    tau_j = np.sort(rng.uniform(tau_s[0] - 0.01, tau_s[-1] + 0.01, n_new))
    if rng.random() < 0.3:  # samples exactly on leader samples, as at the ends of a retiming
        tau_j[rng.integers(0, n_new, 3)] = tau_s[rng.integers(0, n_lead, 3)]
        tau_j.sort()
    sigma = rng.uniform(1.0, 2.0, n_lead)
    speed, acc = rng.uniform(0.0, 8.0, n_new), rng.uniform(0.0, 5.0, n_new)
    moving = rng.random(n_new) < p_moving
    want = _numpy_excess(sigma, tau_s, tau_j, speed, acc, moving=moving, max_accel=4.0, max_speed=7.0)
    got = np.full(n_lead, -1.0)
    over = refine_excess_kernel(sigma, tau_s, tau_j, speed, acc, moving, 4.0, 7.0, got)
    assert over == (want is not None)
    if want is not None:
        np.testing.assert_array_equal(got, want)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 300), st.floats(0.003, 0.05), st.booleans())
def test_retime_kernel_is_the_numpy_form(seed: int, n: int, dt: float, flat: bool) -> None:
    from agri_formation.kernels import retime_kernel

    rng = np.random.default_rng(seed)
    tau = np.cumsum(rng.uniform(0.001, 0.03, n))
    sigma = np.ones(n) if flat else 1.0 + rng.uniform(0.0, 1.5, n)
    xy, z, yaw = rng.normal(0.0, 10.0, (n, 2)), rng.uniform(0.0, 5.0, n), rng.normal(0.0, 3.0, n)
    # retime's numpy form (before the kernel)
    t_new = np.concatenate(([0.0], np.cumsum(0.5 * (sigma[1:] + sigma[:-1]) * np.diff(tau))))
    total = float(t_new[-1])
    m = max(int(np.ceil(total / dt - 1e-9)), 1)
    grid = np.arange(m + 1, dtype=np.float64) * dt
    tau_j = np.interp(grid * (total / (m * dt)), t_new, tau)
    idx = np.clip(np.searchsorted(tau, tau_j, side="right") - 1, 0, n - 1)
    t_got, grid_got, tau_got, xy_got, z_got, yaw_got, idx_got = retime_kernel(tau, sigma, dt, xy, z, yaw)
    np.testing.assert_array_equal(t_got, t_new)
    np.testing.assert_array_equal(grid_got, grid)
    np.testing.assert_array_equal(tau_got, tau_j)
    np.testing.assert_array_equal(xy_got, np.stack([np.interp(tau_j, tau, xy[:, k]) for k in range(2)], axis=1))
    np.testing.assert_array_equal(z_got, np.interp(tau_j, tau, z))
    np.testing.assert_array_equal(yaw_got, np.interp(tau_j, tau, yaw))
    np.testing.assert_array_equal(idx_got, idx)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(3, 200), st.integers(1, 4), st.floats(0.0, 0.3), st.booleans())
def test_moving_kinematics_kernel_is_kinematics_where_moving(seed: int, m: int, n: int, p_change: float,
                                                             uniform: bool) -> None:
    """The refinement's kinematics (only where a drone moves relative to the leader) equal the
    whole kinematics there, bit for bit, and mark the same samples."""
    from agri_formation.diff_kernels import kinematics_kernel, moving_kinematics_kernel

    rng = np.random.default_rng(seed)
    t = np.arange(m) * 0.01 if uniform else np.cumsum(rng.uniform(0.005, 0.02, m))
    leader = np.cumsum(rng.normal(0.0, 0.05, (m, 2)), axis=0)
    s = np.repeat(rng.normal(0.0, 5.0, (n, 1)), m, axis=1)
    changing = rng.random(m - 1) < p_change
    for k in np.flatnonzero(changing):  # a drone's lateral coordinate changes only where marked
        s[rng.integers(n), k + 1:] += rng.normal(0.0, 0.1)
    pos = np.zeros((n, m, 3))
    pos[..., :2] = leader[None] + s[..., None] * np.array([0.0, 1.0])
    speed, acc, mov = np.empty(m), np.empty(m), np.empty(m, dtype=np.bool_)
    kinematics_kernel(t, pos, leader, speed, acc, mov, changing, True)
    speed2, acc2, mov2 = np.empty(m), np.empty(m), np.empty(m, dtype=np.bool_)
    axis = np.tile([0.0, 1.0], (m, 1))
    moving_kinematics_kernel(t, s, leader, axis, np.zeros(m), speed2, acc2, mov2, changing, False)
    assert np.array_equal(mov, mov2)
    assert np.array_equal(speed[mov], speed2[mov])
    assert np.array_equal(acc[mov], acc2[mov])
    moving_kinematics_kernel(t, s, leader, axis, np.zeros(m), speed2, acc2, mov2, changing, True)  # the leader's too
    assert np.array_equal(speed, speed2)
    assert np.array_equal(acc, acc2)
    assert np.array_equal(mov, mov2)
    assert np.array_equal(speed[mov], speed2[mov])
    assert np.array_equal(acc[mov], acc2[mov])


@settings(max_examples=80, deadline=None)
@given(st.floats(0.0, 400.0), st.floats(0.5, 12.0), st.floats(0.3, 5.0), st.sampled_from([0.005, 0.01, 0.02]))
def test_progress_profile_is_the_numpy_form(distance: float, speed: float, accel: float, dt: float) -> None:
    """The legs' progress profile (a kernel) is the trapezoid's numpy form bit for bit."""
    from agri_formation.mission import progress_profile

    got = progress_profile(distance, speed, accel, dt)
    if distance <= 0.0:
        assert np.array_equal(got, np.ones(1))
        return
    if distance <= speed**2 / accel:
        t_acc = float(np.sqrt(distance / accel))
        v_top, t_total = accel * t_acc, 2.0 * t_acc
    else:
        t_acc, v_top = speed / accel, speed
        t_total = 2.0 * t_acc + (distance - v_top * t_acc) / v_top
    m = max(int(np.ceil(t_total / dt - 1e-9)), 1)
    t = np.arange(1, m + 1) * dt * (t_total / (m * dt))
    d_acc = 0.5 * accel * t_acc**2
    s = np.where(t < t_acc, 0.5 * accel * t**2,
                 np.where(t <= t_total - t_acc, d_acc + v_top * (t - t_acc),
                          distance - 0.5 * accel * np.maximum(t_total - t, 0.0) ** 2))
    want = np.clip(s / distance, 0.0, 1.0)
    want[-1] = 1.0
    np.testing.assert_array_equal(got, want)

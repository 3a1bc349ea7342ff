"""Separation on a synchronised straight leg when one drone runs late (ROS-free, numpy).

Every drone flies a transit or return leg on one shared progress profile lambda(t), so at
equal time drone k is at ``a_k + lambda d_k``. A drone that runs up to ``tau`` seconds late is
at most ``delta = lambda'_max tau`` behind in progress, where ``lambda'_max = v_peak / L`` is
the profile's largest rate (peak speed over the leg's longest distance). The closest approach
of drones i and j is then the minimum of

    |e + l1 d_i - l2 d_j|,   e = a_i - a_j,

over the band ``{0 <= l1, l2 <= 1, |l1 - l2| <= delta}``: a convex quadratic over a hexagon,
whose minimum is the unconstrained one when it lies inside and otherwise on an edge. This is
exact for the band, and the band holds every pair of progresses that a late drone can meet
(so the bound is on the safe side). Horizontal distances, like the separation check.
"""

from __future__ import annotations

import numpy as np

from agri_common.types import FloatArray


def _segment_min_sq(c: FloatArray, g: FloatArray) -> FloatArray:
    """min over s in [0, 1] of |c + s g|^2, elementwise over leading axes (last axis: xy)."""
    gg = np.sum(g * g, axis=-1)
    s = np.where(gg > 0.0, -np.sum(c * g, axis=-1) / np.where(gg > 0.0, gg, 1.0), 0.0)
    s = np.clip(s, 0.0, 1.0)
    r = c + s[..., None] * g
    out: FloatArray = np.sum(r * r, axis=-1)
    return out


def band_min_distance_m(start_m: FloatArray, end_m: FloatArray, band: FloatArray) -> FloatArray:
    """Closest horizontal approach of any two drones on the leg, one per progress band.

    ``start_m`` and ``end_m`` are (n, >=2); ``band`` (K,) holds progress differences delta >= 0.
    Returns (K,) distances (inf for fewer than two drones).
    """
    a = np.asarray(start_m, dtype=np.float64)[:, :2]
    d = np.asarray(end_m, dtype=np.float64)[:, :2] - a
    n = a.shape[0]
    delta = np.clip(np.asarray(band, dtype=np.float64), 0.0, 1.0)
    if n < 2:
        return np.full(delta.shape, np.inf)
    i, j = np.triu_indices(n, 1)
    e, d1, d2 = a[i] - a[j], d[i], -d[j]  # r(l1, l2) = e + l1 d1 + l2 d2, per pair (P, 2)
    # hexagon vertices (l1, l2) per band: (0,0) (D,0) (1,1-D) (1,1) (1-D,1) (0,D), closed
    zero, one = np.zeros_like(delta), np.ones_like(delta)
    l1 = np.stack([zero, delta, one, one, one - delta, zero, zero], axis=-1)  # (K, 7)
    l2 = np.stack([zero, zero, one - delta, one, one, delta, zero], axis=-1)
    pts = (e[:, None, None, :] + l1[None, :, :, None] * d1[:, None, None, :]
           + l2[None, :, :, None] * d2[:, None, None, :])  # (P, K, 7, 2)
    best = np.min(_segment_min_sq(pts[:, :, :-1], pts[:, :, 1:] - pts[:, :, :-1]), axis=-1)  # (P, K)
    # interior stationary point, where the 2x2 normal equations are regular and it lies in the band
    g11, g22, g12 = np.sum(d1 * d1, axis=1), np.sum(d2 * d2, axis=1), np.sum(d1 * d2, axis=1)
    b1, b2 = -np.sum(d1 * e, axis=1), -np.sum(d2 * e, axis=1)
    det = g11 * g22 - g12 * g12
    regular = det > 1e-9 * np.maximum(g11 * g22, 1e-12)
    safe = np.where(regular, det, 1.0)
    x1, x2 = (g22 * b1 - g12 * b2) / safe, (g11 * b2 - g12 * b1) / safe
    r = e + x1[:, None] * d1 + x2[:, None] * d2
    inner_sq = np.sum(r * r, axis=1)
    inside = (regular[:, None] & (x1 >= 0.0)[:, None] & (x1 <= 1.0)[:, None] & (x2 >= 0.0)[:, None]
              & (x2 <= 1.0)[:, None] & (np.abs(x1 - x2)[:, None] <= delta[None, :]))
    best = np.where(inside, np.minimum(best, inner_sq[:, None]), best)
    out: FloatArray = np.sqrt(np.min(best, axis=0))
    return out


def peak_speed_mps(distance_m: float, speed_mps: float, accel_mps2: float) -> float:
    """Peak speed of the trapezoidal profile of ``distance_m`` (triangular when it is short)."""
    return float(min(speed_mps, np.sqrt(max(distance_m, 0.0) * accel_mps2)))


def desync_safe_speed_mps(
    start_m: FloatArray, end_m: FloatArray, *, speed_mps: float, accel_mps2: float, late_s: float,
    separation_m: float, floor_mps: float, n_candidates: int = 48,
) -> float:
    """The highest cruise speed in [floor_mps, speed_mps] at which, when any one drone runs up to
    ``late_s`` behind, every pair stays ``separation_m`` apart on the leg; ``floor_mps`` when none does.
    """
    dist = float(np.max(np.linalg.norm(np.asarray(end_m)[:, :2] - np.asarray(start_m)[:, :2], axis=1)))
    if dist <= 0.0 or late_s <= 0.0:
        return speed_mps
    full = band_min_distance_m(start_m, end_m, np.array([peak_speed_mps(dist, speed_mps, accel_mps2) * late_s / dist]))
    if full[0] >= separation_m:  # legs abreast (every echelon leg): no search
        return speed_mps
    speeds = np.geomspace(speed_mps, min(floor_mps, speed_mps), n_candidates)
    peaks = np.array([peak_speed_mps(dist, float(v), accel_mps2) for v in speeds])
    ok = band_min_distance_m(start_m, end_m, peaks * late_s / dist) >= separation_m
    return float(speeds[np.argmax(ok)]) if np.any(ok) else float(min(floor_mps, speed_mps))

"""numba kernels of the planner's per-point work outside the time law.

- :func:`straight_leg_points`: the fixed-step APF points of straight legs (the
  arithmetic of the per-leg formula ``a + j * (delta / |b - a|) (b - a)``, bit for bit);
- :func:`segments_clear`: which legs stay outside every barrier band;
- :func:`convex_excursion`: each point's distance outside a convex polygon (0 inside);
- :func:`keepout_scan`: entries into keep-out discs and the least clearance of a point
  sequence.

They replace vectorised numpy whose many small passes over a few thousand points cost
more in call overhead and temporaries than in arithmetic. The tests hold each kernel to
its plain formulation (``test_path_kernels.py``, ``test_fast_paths.py``). Signatures are
given, so the kernels are compiled or loaded from numba's cache (``cache=True``) at
import, never during a plan. No fast-math.
"""

from __future__ import annotations

import math

import numpy as np

from agri_common.jit import jit_signature as jit
from agri_common.types import BoolArray, FloatArray, IntArray


@jit("Tuple((float64[:, :], int64[:], int64[:]))(float64[:, :], float64[:, :], float64, float64)")
def straight_leg_points(
    a: FloatArray, b: FloatArray, delta_m: float, tol_m: float
) -> tuple[FloatArray, IntArray, IntArray]:  # pragma: no cover - numba
    """``(points, counts, steps)`` of the straight legs ``a[k] -> b[k]`` (L, 2).

    Leg ``k`` has ``steps[k] = 0`` if ``|b - a| <= tol`` else
    ``min(ceil((|b - a| - tol) / delta), floor(|b - a| / delta))`` steps of ``delta``, then
    the goal itself unless the last step lands on it exactly; ``counts[k]`` points in all,
    stored leg after leg in ``points``. ``|b - a|`` is libm's ``hypot`` (as ``np.hypot``;
    Python's ``math.hypot`` rounds differently in about 0.5 % of cases).
    """
    n_legs = a.shape[0]
    dist = np.empty(n_legs)
    steps = np.empty(n_legs, dtype=np.int64)
    counts = np.empty(n_legs, dtype=np.int64)
    total = 0
    for k in range(n_legs):
        d = math.hypot(b[k, 0] - a[k, 0], b[k, 1] - a[k, 1])
        dist[k] = d
        n = 0.0 if d <= tol_m else min(math.ceil((d - tol_m) / delta_m), math.floor(d / delta_m))
        steps[k] = int(n)
        counts[k] = steps[k] + (1 if d - n * delta_m > 0 else 0)
        total += counts[k]
    pts = np.empty((total, 2))
    q = 0
    for k in range(n_legs):
        scale = delta_m / max(dist[k], 1e-300)
        ux = scale * (b[k, 0] - a[k, 0])
        uy = scale * (b[k, 1] - a[k, 1])
        for j in range(1, steps[k] + 1):
            pts[q, 0] = a[k, 0] + j * ux
            pts[q, 1] = a[k, 1] + j * uy
            q += 1
        if counts[k] > steps[k]:
            pts[q, 0] = b[k, 0]
            pts[q, 1] = b[k, 1]
            q += 1
    return pts, counts, steps


@jit("boolean[:](float64[:, :], float64[:, :], float64[:, :], float64)")
def segments_clear(a: FloatArray, b: FloatArray, obs: FloatArray, rho0_m: float) -> BoolArray:  # pragma: no cover
    """True where segment ``a[k] -> b[k]`` keeps at least ``rho0_m`` from every disc
    ``obs`` (K, 3) rows ``(x, y, r)``: the closest point of the segment to each centre."""
    out = np.ones(a.shape[0], dtype=np.bool_)
    for k in range(a.shape[0]):
        abx, aby = b[k, 0] - a[k, 0], b[k, 1] - a[k, 1]
        len2 = max(abx * abx + aby * aby, 1e-300)
        for o in range(obs.shape[0]):
            t = ((obs[o, 0] - a[k, 0]) * abx + (obs[o, 1] - a[k, 1]) * aby) / len2
            t = min(max(t, 0.0), 1.0)
            d = math.hypot(a[k, 0] + t * abx - obs[o, 0], a[k, 1] + t * aby - obs[o, 1]) - obs[o, 2]
            if not d >= rho0_m:
                out[k] = False
                break
    return out


@jit("float64[:](float64[:, :], float64[:, :])")
def convex_excursion(ring: FloatArray, pts: FloatArray) -> FloatArray:  # pragma: no cover - numba
    """Distance (m) of each point (N, 2) outside the convex polygon ``ring`` (E + 1, 2),
    closed, counter-clockwise, without repeated vertices; 0 for a point inside or on it.

    A point left of (or on) every edge is inside; any other point is outside, and its
    distance to the polygon is its distance to the nearest edge segment.
    """
    n_edges = ring.shape[0] - 1
    out = np.zeros(pts.shape[0])
    for i in range(pts.shape[0]):
        x, y = pts[i, 0], pts[i, 1]
        inside = True
        for e in range(n_edges):
            ex, ey = ring[e + 1, 0] - ring[e, 0], ring[e + 1, 1] - ring[e, 1]
            if ex * (y - ring[e, 1]) - ey * (x - ring[e, 0]) < 0.0:
                inside = False
                break
        if inside:
            continue
        best2 = np.inf
        for e in range(n_edges):
            ax, ay = ring[e, 0], ring[e, 1]
            ex, ey = ring[e + 1, 0] - ax, ring[e + 1, 1] - ay
            t = ((x - ax) * ex + (y - ay) * ey) / (ex * ex + ey * ey)
            t = min(max(t, 0.0), 1.0)
            dx, dy = x - ax - t * ex, y - ay - t * ey
            best2 = min(best2, dx * dx + dy * dy)
        out[i] = math.sqrt(best2)
    return out


@jit("Tuple((int64, float64))(float64[:, :], Array(float64, 2, 'A', readonly=True))")
def keepout_scan(obs: FloatArray, pts: FloatArray) -> tuple[int, float]:  # pragma: no cover - numba
    """``(entries, least clearance)`` of the point sequence ``pts`` (N, 2) against the
    discs ``obs`` (K, 3): an entry is a point inside a disc (``|p - c| - r < 0``) whose
    predecessor is not inside that disc; the clearance is the least ``|p - c| - r``
    (``|.|`` as ``sqrt(dx^2 + dy^2)``, within an ulp of ``np.hypot``)."""
    entries = 0
    best = np.inf
    for o in range(obs.shape[0]):
        cx, cy, r = obs[o, 0], obs[o, 1], obs[o, 2]
        near2 = np.inf
        for i in range(pts.shape[0]):
            dx, dy = pts[i, 0] - cx, pts[i, 1] - cy
            near2 = min(near2, dx * dx + dy * dy)
        d_min = math.sqrt(near2) - r  # sqrt and "- r" are monotone: the least clearance
        best = min(best, d_min)
        if d_min >= 0.0:
            continue  # no point inside this disc
        was_inside = False
        for i in range(pts.shape[0]):
            dx, dy = pts[i, 0] - cx, pts[i, 1] - cy
            inside = math.sqrt(dx * dx + dy * dy) - r < 0.0
            if inside and not was_inside:
                entries += 1
            was_inside = inside
    return entries, best

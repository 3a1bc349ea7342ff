"""numba kernels of the guarantee checks: keep-out clearance, separation, convex containment.

They evaluate every sample (the checks are the safety net: nothing is skipped) with the
same arithmetic as the numpy forms in :mod:`agri_formation.checks`
(``sqrt((x - cx)**2 + (y - cy)**2) - r``, the pairwise squared distances summed over the
coordinates in order, the half-plane test of each edge of a counter-clockwise ring),
in one pass and without temporaries. IEEE arithmetic (:func:`agri_common.jit.jit`).
"""

from __future__ import annotations

import math

import numpy as np

from agri_common.jit import jit
from agri_common.types import BoolArray, FloatArray


@jit
def _min4(x: FloatArray, cx: float, cy: float) -> float:
    """Smallest ``(x - cx)**2 + (y - cy)**2`` over the rows (x, y, ...) of ``x`` (L, >=2), in
    four interleaved running minima (independent chains; a minimum is exact in any order)."""
    m0 = m1 = m2 = m3 = np.inf
    n = x.shape[0]
    q = 0
    while q + 4 <= n:
        dx, dy = x[q, 0] - cx, x[q, 1] - cy
        d0 = dx * dx + dy * dy
        dx, dy = x[q + 1, 0] - cx, x[q + 1, 1] - cy
        d1 = dx * dx + dy * dy
        dx, dy = x[q + 2, 0] - cx, x[q + 2, 1] - cy
        d2 = dx * dx + dy * dy
        dx, dy = x[q + 3, 0] - cx, x[q + 3, 1] - cy
        d3 = dx * dx + dy * dy
        m0 = d0 if d0 < m0 else m0
        m1 = d1 if d1 < m1 else m1
        m2 = d2 if d2 < m2 else m2
        m3 = d3 if d3 < m3 else m3
        q += 4
    while q < n:
        dx, dy = x[q, 0] - cx, x[q, 1] - cy
        d0 = dx * dx + dy * dy
        m0 = d0 if d0 < m0 else m0
        q += 1
    return min(m0, m1, m2, m3)


@jit
def clearance_min_kernel(positions: FloatArray, centers: FloatArray, radii: FloatArray) -> tuple[float, int, int]:
    """Smallest ``|p - c| - r`` over every sample and keep-out, and a (drone, sample) where it
    is reached (the first in drone-major order, found after the minimum). Per keep-out the
    smallest squared distance is found and its root taken once: ``sqrt`` and the
    subtraction are monotone (correctly rounded), so the value is the element-wise form's
    exactly."""
    n, m = positions.shape[0], positions.shape[1]
    flat = positions.reshape(n * m, positions.shape[2])
    best, bj, b2 = np.inf, -1, np.inf
    for j in range(centers.shape[0]):
        d2_min = _min4(flat, centers[j, 0], centers[j, 1])
        d = math.sqrt(d2_min) - radii[j]
        if d < best:
            best, bj, b2 = d, j, d2_min
    if bj >= 0:
        cx, cy = centers[bj, 0], centers[bj, 1]
        for q in range(n * m):
            dx, dy = flat[q, 0] - cx, flat[q, 1] - cy
            if dx * dx + dy * dy == b2:
                return best, q // m, q % m
    return best, 0, 0


@jit
def separation_min_kernel(positions: FloatArray) -> tuple[float, int]:
    """Smallest distance between two drones at equal time, and the first sample where it is
    reached (the root of the smallest squared distance: the element-wise form's value
    exactly). Pair by pair into a per-sample running minimum of the squared distances (a loop
    without exits or index tracking, which vectorises), then its first minimum."""
    n, m, dim = positions.shape
    row = np.full(m, np.inf)
    for i in range(n):
        for j in range(i + 1, n):
            pi, pj = positions[i], positions[j]
            if dim == 3:
                for k in range(m):
                    dx = pi[k, 0] - pj[k, 0]
                    dy = pi[k, 1] - pj[k, 1]
                    dz = pi[k, 2] - pj[k, 2]
                    row[k] = min(row[k], dx * dx + dy * dy + dz * dz)
            else:
                for k in range(m):
                    d = pi[k, 0] - pj[k, 0]
                    d2 = d * d
                    for c in range(1, dim):
                        d = pi[k, c] - pj[k, c]
                        d2 += d * d
                    row[k] = min(row[k], d2)
    best2, bk = np.inf, 0
    for k in range(m):
        if row[k] < best2:
            best2, bk = row[k], k
    return math.sqrt(best2), bk


@jit
def _inside(x: float, y: float, ring: FloatArray, slack: FloatArray) -> bool:
    for e in range(ring.shape[0] - 1):
        ax, ay, bx, by = ring[e, 0], ring[e, 1], ring[e + 1, 0], ring[e + 1, 1]
        if slack[e] > 0.0 and (bx - ax) * (y - ay) - (by - ay) * (x - ax) < -slack[e]:
            return False
    return True


@jit
def inside_convex_kernel(xy: FloatArray, sel: BoolArray, ring: FloatArray, slack: FloatArray, out: BoolArray) -> int:
    """``out[i, k]``: sample (i, k) of (n, M, >=2) ``xy`` is on the inner side of every edge of
    the counter-clockwise ``ring`` (within ``slack`` per edge, the tolerance times its length;
    edges of zero length are skipped), for the samples (i, k) where ``sel[i, k]`` (an (n, M) mask;
    False elsewhere). Returns how many selected samples are outside.

    A drone with most of its samples selected is tested edge by edge over all its samples (a
    loop without exits, which vectorises), the others sample by sample on the selected ones:
    the same test, decision for decision."""
    n, m = xy.shape[0], xy.shape[1]
    outside = 0
    bad = np.empty(m, dtype=np.uint8)
    for i in range(n):
        chosen = 0
        for k in range(m):
            chosen += sel[i, k]
        if 2 * chosen > m:
            p = xy[i]
            for k in range(m):
                bad[k] = 0
            for e in range(ring.shape[0] - 1):
                if slack[e] > 0.0:
                    ax, ay, bx, by, sl = ring[e, 0], ring[e, 1], ring[e + 1, 0], ring[e + 1, 1], slack[e]
                    for k in range(m):
                        bad[k] |= (bx - ax) * (p[k, 1] - ay) - (by - ay) * (p[k, 0] - ax) < -sl
            for k in range(m):
                out[i, k] = sel[i, k] and bad[k] == 0
                outside += sel[i, k] and bad[k] != 0
            continue
        for k in range(m):
            if sel[i, k]:
                out[i, k] = _inside(xy[i, k, 0], xy[i, k, 1], ring, slack)
                if not out[i, k]:
                    outside += 1
            else:
                out[i, k] = False
    return outside

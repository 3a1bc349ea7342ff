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
def clearance_min_kernel(positions: FloatArray, centers: FloatArray, radii: FloatArray) -> tuple[float, int, int]:
    """Smallest ``|p - c| - r`` over every sample and keep-out, and its (drone, sample) (first one)."""
    n, m = positions.shape[0], positions.shape[1]
    best, bi, bk = np.inf, 0, 0
    for i in range(n):
        for k in range(m):
            x, y = positions[i, k, 0], positions[i, k, 1]
            d = np.inf
            for j in range(centers.shape[0]):
                dx = x - centers[j, 0]
                dy = y - centers[j, 1]
                d = min(d, math.sqrt(dx * dx + dy * dy) - radii[j])
            if d < best:
                best, bi, bk = d, i, k
    return best, bi, bk


@jit
def separation_min_kernel(positions: FloatArray) -> tuple[float, int]:
    """Smallest distance between two drones at equal time, and its sample (first one)."""
    n, m, dim = positions.shape
    best, bk = np.inf, 0
    for k in range(m):
        best2 = np.inf
        for i in range(n):
            for j in range(i + 1, n):
                d = positions[i, k, 0] - positions[j, k, 0]
                d2 = d * d
                for c in range(1, dim):
                    d = positions[i, k, c] - positions[j, k, c]
                    d2 += d * d
                best2 = min(best2, d2)
        dk = math.sqrt(best2)
        if dk < best:
            best, bk = dk, k
    return best, bk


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
    edges of zero length are skipped), for the samples where ``sel[k]`` (False elsewhere).
    Returns how many selected samples are outside."""
    outside = 0
    for i in range(xy.shape[0]):
        for k in range(xy.shape[1]):
            if sel[k]:
                out[i, k] = _inside(xy[i, k, 0], xy[i, k, 1], ring, slack)
                if not out[i, k]:
                    outside += 1
            else:
                out[i, k] = False
    return outside

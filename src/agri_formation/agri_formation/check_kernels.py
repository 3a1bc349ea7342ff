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
    """Smallest ``|p - c| - r`` over every sample and keep-out, and a (drone, sample) where it
    is reached. Per keep-out the smallest squared distance is found and its root taken once:
    ``sqrt`` and the subtraction are monotone (correctly rounded), so the value is the
    element-wise form's exactly."""
    n, m = positions.shape[0], positions.shape[1]
    best, bi, bk = np.inf, 0, 0
    for j in range(centers.shape[0]):
        cx, cy = centers[j, 0], centers[j, 1]
        d2_min, ji, jk = np.inf, 0, 0
        for i in range(n):
            for k in range(m):
                dx = positions[i, k, 0] - cx
                dy = positions[i, k, 1] - cy
                d2 = dx * dx + dy * dy
                if d2 < d2_min:
                    d2_min, ji, jk = d2, i, k
        d = math.sqrt(d2_min) - radii[j]
        if d < best:
            best, bi, bk = d, ji, jk
    return best, bi, bk


@jit
def separation_min_kernel(positions: FloatArray) -> tuple[float, int]:
    """Smallest distance between two drones at equal time, and a sample where it is reached
    (the root of the smallest squared distance: the element-wise form's value exactly)."""
    n, m, dim = positions.shape
    best2, bk = np.inf, 0
    for k in range(m):
        for i in range(n):
            for j in range(i + 1, n):
                d = positions[i, k, 0] - positions[j, k, 0]
                d2 = d * d
                for c in range(1, dim):
                    d = positions[i, k, c] - positions[j, k, c]
                    d2 += d * d
                if d2 < best2:
                    best2, bk = d2, k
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

"""numba helpers of section control's pass stamps: straight stretches of a pass stamped as
one capsule instead of a disc every step.

A pass's samples that lie on one straight line (a lane, the straight ends of a detour's
run) are covered by the capsule of the line's first and last sample, the coverage model's
own shape (:mod:`agri_common.coverage` rasters each pass as capsules of its polyline); its
row spans cost two end discs and one band per row however long the stretch is. The
capsule is shrunk by the straightness tolerance, so that it lies inside the coverage
model's capsules of the samples.
"""

# ruff: noqa: PLR0917  (numba kernels take positional arguments only)
from __future__ import annotations

import math

from agri_common.jit import jit_fast as njit
from agri_common.types import BoolArray, FloatArray

STRAIGHT_TOLERANCE_M = 1e-3
"""How far a sample may be from the segment of a straight stretch (m; the coverage model
simplifies a pass to within 2 mm); the stretch's capsule is this much narrower than the discs."""


@njit
def straight_end(xy: FloatArray, on: BoolArray, k: int, tol: float) -> int:
    """The last sample ``m >= k`` such that the samples ``k .. m`` are all on (``on``),
    advance along the direction of the first step and lie within ``tol`` of the segment
    from sample ``k`` to sample ``m``; ``k`` when there is no such ``m > k``.

    In the frame of the first step (``a`` along, ``p`` across), a line through sample ``k``
    of slope ``s`` passes within ``tol`` of a sample iff ``(p - tol) / a <= s <= (p + tol) / a``:
    the slopes every sample so far allows form one interval, and a sample ends the stretch
    when its own slope ``p / a`` is in the interval of the samples before it."""
    n = xy.shape[0]
    if k + 1 >= n or not on[k + 1]:
        return k
    px, py = xy[k, 0], xy[k, 1]
    dx, dy = xy[k + 1, 0] - px, xy[k + 1, 1] - py
    step = math.sqrt(dx * dx + dy * dy)
    if step == 0.0:
        return k
    ux, uy = dx / step, dy / step
    s_lo, s_hi = -math.inf, math.inf
    best, along = k, 0.0
    m = k + 1
    while m < n and on[m]:
        qx, qy = xy[m, 0] - px, xy[m, 1] - py
        a = qx * ux + qy * uy
        if a <= along:
            break
        inv = 1.0 / a
        slope = (qy * ux - qx * uy) * inv
        if slope < s_lo or slope > s_hi:
            break
        best, along = m, a
        s_lo, s_hi = max(s_lo, slope - tol * inv), min(s_hi, slope + tol * inv)
        if s_lo > s_hi:
            break
        m += 1
    return best


@njit
def capsule_rows(y0: float, res: float, ny: int, ay: float, by: float, r: float) -> tuple[int, int]:
    """First and last raster row whose centre line the capsule of radius ``r`` around a
    segment with end ordinates ``ay``, ``by`` can cut."""
    i_lo = max(math.ceil((min(ay, by) - r - y0) / res - 0.5), 0)
    i_hi = min(math.floor((max(ay, by) + r - y0) / res - 0.5), ny - 1)
    return i_lo, i_hi


@njit
def capsule_span(
    x0: float, y0: float, res: float, nx: int, ax: float, ay: float, bx: float, by: float, r: float, i: int,
) -> tuple[int, int]:
    """Columns (first, last; first > last: none) of raster row ``i`` whose cell centres are
    within ``r`` of the segment a-b: the hull of the end discs' chords and the straight
    band's chord (``agri_common.coverage``'s capsule spans, one row)."""
    y = y0 + (i + 0.5) * res
    lo, hi = math.inf, -math.inf
    for px, py in ((ax, ay), (bx, by)):
        w2 = r * r - (y - py) * (y - py)
        if w2 >= 0.0:
            w = math.sqrt(w2)
            lo, hi = min(lo, px - w), max(hi, px + w)
    dx, dy = bx - ax, by - ay
    l2 = dx * dx + dy * dy
    if l2 > 0.0:
        rl = r * math.sqrt(l2)
        q = (y - ay) * dy  # the projection's parameter times l2 is (x - ax) dx + q, in [0, l2]
        m = dx * (y - ay)  # the distance from the line times |d| is |m - dy (x - ax)|, <= r |d|
        if dx != 0.0:
            t1, t2 = ax - q / dx, ax + (l2 - q) / dx
            tlo, thi = min(t1, t2), max(t1, t2)
        elif q >= 0.0 and q <= l2:
            tlo, thi = -math.inf, math.inf
        else:
            tlo, thi = math.inf, -math.inf
        if dy != 0.0:
            c1, c2 = ax + (m - rl) / dy, ax + (m + rl) / dy
            clo, chi = min(c1, c2), max(c1, c2)
        elif abs(m) <= rl:
            clo, chi = -math.inf, math.inf
        else:
            clo, chi = math.inf, -math.inf
        slo, shi = max(tlo, clo), min(thi, chi)
        if slo <= shi:
            lo, hi = min(lo, slo), max(hi, shi)
    if not (lo <= hi):
        return 0, -1
    j_lo = max(math.ceil((lo - x0) / res - 0.5), 0)
    j_hi = min(math.floor((hi - x0) / res - 0.5), nx - 1)
    return j_lo, j_hi

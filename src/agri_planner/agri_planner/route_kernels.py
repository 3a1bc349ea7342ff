"""numba kernels of the coverage route (:mod:`agri_planner.route`).

- :func:`strips_kernel`: the pass strips of a field at a pass angle (the along-track
  extent of the field within each swath strip, from the vertices inside the strip and
  the edge crossings of its two lines);
- :func:`route_points_kernel`: the boustrophedon targets and leg kinds from the strips;
- :func:`convex_ccw_ring`: a ring's convexity and counter-clockwise form.

The arithmetic is that of the numpy/Python formulation they replaced, operation for
operation (``np.linspace`` is ``i * step + start`` with the stop itself last), so the
routes are bit-identical; ``test_route_kernels.py`` holds them to that formulation and
to a shapely overlay. Compiled at import (signatures, ``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np

from agri_common.jit import jit_signature as jit
from agri_common.types import FloatArray, IntArray, UInt8Array


@jit("Tuple((float64[:, :], int64))(float64[:, :], int64[:], float64, float64, float64)")
def strips_kernel(
    xy: FloatArray, edge_start: IntArray, angle_rad: float, swath_m: float, width_slack_m: float
) -> tuple[FloatArray, int]:  # pragma: no cover - numba
    """``(strips, n_passes)``: rows ``(c, s_min, s_max)`` of each pass's swath strip
    clipped to the field, in the frame rotated by ``-angle_rad`` about the origin
    (shapely ``affinity.rotate``'s arithmetic), and the number of passes across it.

    ``xy`` (V, 2) are the vertices of every closed ring, ``edge_start`` the index of the
    first vertex of each edge (its end is the next vertex). Strips that meet the field in
    zero area (only along a line or at a point) are left out.
    """
    cosp, sinp = math.cos(-angle_rad), math.sin(-angle_rad)
    cosp = 0.0 if abs(cosp) < 2.5e-16 else cosp
    sinp = 0.0 if abs(sinp) < 2.5e-16 else sinp
    nv = xy.shape[0]
    s = np.empty(nv)
    c = np.empty(nv)
    for i in range(nv):
        s[i] = cosp * xy[i, 0] + -sinp * xy[i, 1]
        c[i] = sinp * xy[i, 0] + cosp * xy[i, 1]
    c_min, c_max = c.min(), c.max()
    n = max(1, math.ceil((c_max - c_min - width_slack_m) / swath_m))
    first = c_min + 0.5 * ((c_max - c_min) - n * swath_m) + 0.5 * swath_m
    out = np.empty((n, 3))
    m = 0
    for k in range(n):
        ck = first + k * swath_m
        lo, hi = ck - 0.5 * swath_m, ck + 0.5 * swath_m
        if not (lo < c_max and hi > c_min):
            continue
        s_lo, s_hi = np.inf, -np.inf
        for e in edge_start:
            a_s, a_c, b_s, b_c = s[e], c[e], s[e + 1], c[e + 1]
            if lo <= a_c <= hi:
                s_lo, s_hi = min(s_lo, a_s), max(s_hi, a_s)
            for line in (lo, hi):
                da, db = a_c - line, b_c - line
                if da * db < 0:
                    s_x = a_s + da / (da - db) * (b_s - a_s)
                    s_lo, s_hi = min(s_lo, s_x), max(s_hi, s_x)
        out[m, 0], out[m, 1], out[m, 2] = ck, s_lo, s_hi
        m += 1
    return out[:m].copy(), n


@jit("Tuple((float64[:, :], uint8[:]))(float64[:, :], float64, float64, int64, float64, uint8, uint8)")
def route_points_kernel(  # noqa: PLR0917 - numba kernels take positional arguments
    strips: FloatArray, spacing_m: float, runout_m: float, n_arc: int, angle_rad: float, pass_kind: int,
    turn_kind: int,
) -> tuple[FloatArray, UInt8Array]:  # pragma: no cover - numba
    """Targets (M, 2) in the world frame and the kind of each leg (M - 1,).

    Passes alternate direction, each cut into legs of at most ``spacing_m``; between two
    passes the turn runs ``runout_m`` beyond the later pass end, then a half circle of
    ``n_arc`` steps onto the next pass line. Targets closer than 1e-9 m to the previous
    one before it are dropped with their leg.
    """
    n_strips = strips.shape[0]
    cap = 1
    for k in range(n_strips):
        cap += 1 + math.ceil(abs(strips[k, 2] - strips[k, 1]) / spacing_m) + 2 + n_arc
    local = np.empty((cap, 2))
    kinds = np.empty(cap, dtype=np.uint8)
    q = 0
    forward = True
    for k in range(n_strips):
        c, a, b = strips[k, 0], strips[k, 1], strips[k, 2]
        start, end = (a, b) if forward else (b, a)
        if k > 0:
            kinds[q - 1] = turn_kind  # from the turn's last target to this pass's start
        local[q, 0], local[q, 1] = start, c
        q += 1
        n_legs = max(1, math.ceil(abs(end - start) / spacing_m - 1e-9))
        step = (end - start) / n_legs
        for j in range(1, n_legs + 1):
            kinds[q - 1] = pass_kind
            local[q, 0] = j * step + start if j < n_legs else end
            local[q, 1] = c
            q += 1
        if k + 1 < n_strips:
            c_next, a_next, b_next = strips[k + 1, 0], strips[k + 1, 1], strips[k + 1, 2]
            sign = 1.0 if forward else -1.0
            s_turn = (max(b, b_next) if forward else min(a, a_next)) + sign * runout_m
            radius = 0.5 * (c_next - c)
            kinds[q - 1] = turn_kind
            local[q, 0], local[q, 1] = s_turn, c
            q += 1
            th_step = math.pi / n_arc
            for j in range(1, n_arc + 1):
                th = j * th_step if j < n_arc else math.pi
                kinds[q - 1] = turn_kind
                local[q, 0] = s_turn + sign * radius * math.sin(th)
                local[q, 1] = c + radius * (1.0 - math.cos(th))
                q += 1
        forward = not forward
    ca, sa = math.cos(angle_rad), math.sin(angle_rad)
    world = np.empty((q, 2))
    out_kinds = np.empty(max(q - 1, 0), dtype=np.uint8)
    m = 0
    px = py = 0.0
    for i in range(q):
        x = ca * local[i, 0] - sa * local[i, 1]
        y = sa * local[i, 0] + ca * local[i, 1]
        near = i > 0 and not math.hypot(x - px, y - py) > 1e-9  # to the previous target
        px, py = x, y
        if near:
            continue
        if i > 0:
            out_kinds[m - 1] = kinds[i - 1]
        world[m, 0], world[m, 1] = x, y
        m += 1
    return world[:m].copy(), out_kinds[: max(m - 1, 0)].copy()


@jit("Tuple((boolean, float64[:, :]))(float64[:, :])")
def convex_ccw_ring(ring: FloatArray) -> tuple[bool, FloatArray]:  # pragma: no cover - numba
    """``(convex, ccw)``: whether the closed ring (V, 2) is convex, and its vertices
    without repeats, counter-clockwise and closed (E + 1, 2)."""
    nv = ring.shape[0]
    keep = np.zeros(nv - 1, dtype=np.bool_)
    for i in range(nv - 1):
        keep[i] = ring[i + 1, 0] != ring[i, 0] or ring[i + 1, 1] != ring[i, 1]
    idx = np.flatnonzero(keep)
    ne = idx.shape[0]
    pos = True
    neg = True
    for k in range(ne):
        i, j = idx[k], idx[(k + 1) % ne]
        ex, ey = ring[i + 1, 0] - ring[i, 0], ring[i + 1, 1] - ring[i, 1]
        fx, fy = ring[j + 1, 0] - ring[j, 0], ring[j + 1, 1] - ring[j, 1]
        turn = ex * fy - ey * fx
        pos = pos and turn >= 0
        neg = neg and turn <= 0
    out = np.empty((ne + 1, 2))
    for k in range(ne):
        src = idx[ne - 1 - k] if neg else idx[k]
        out[k, 0], out[k, 1] = ring[src, 0], ring[src, 1]
    out[ne, 0], out[ne, 1] = out[0, 0], out[0, 1]
    return pos or neg, out

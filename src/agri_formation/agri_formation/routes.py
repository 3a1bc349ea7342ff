"""Transit and return routes whose legs stay apart in space, not only in time (ROS-free, numpy).

A leg on which every drone moves along one direction ``u`` keeps each pair at least the
perpendicular offset ``|(p_i - p_j) x u|`` of their parallel lines apart, however far either
has got along its own: so a drone running late on it cannot close on another. An *echelon*
route from formation ``a`` to formation ``b`` has two such legs: along ``u`` from ``a_k`` to
``r_k``, then along ``w`` from ``r_k`` to ``b_k``, with ``r_k`` where the line through ``a_k``
along ``u`` meets the line through ``b_k`` along ``w``. ``u`` and ``w`` are taken from the
directions along which ``a`` (resp. ``b``) is spread at least the separation apart.

A *lead-in* ends the transit with a leg straight along the first pass's heading (abreast,
like the passes); a *lead-out* starts the return straight on from the last pass.
"""

from __future__ import annotations

import numpy as np

from agri_common.types import FloatArray

N_DIRECTIONS = 24  # candidate leg directions over half a turn (7.5 deg apart)
LEAD_M = 10.0  # length of a lead-in / lead-out leg (m)
MAX_STRETCH = 1.8  # an echelon route is dropped when its legs' longest flights add up to this x the direct
MAX_CHECKS = 40  # echelon routes checked per lead option, shortest first, until one passes


def spread_directions(points_xy: FloatArray, separation_m: float) -> FloatArray:
    """(K, 2) unit directions u along which every pair of ``points_xy`` (n, 2) is
    ``separation_m`` or more apart across the lines they fly (|(p_i - p_j) x u|)."""
    ang = np.arange(N_DIRECTIONS) * np.pi / N_DIRECTIONS
    u = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    n = points_xy.shape[0]
    if n < 2:
        return u
    i, j = np.triu_indices(n, 1)
    e = points_xy[i] - points_xy[j]  # (P, 2)
    across = np.abs(e[:, None, 0] * u[None, :, 1] - e[:, None, 1] * u[None, :, 0])  # (P, K)
    out: FloatArray = u[np.all(across >= separation_m, axis=0)]
    return out


def echelon_waypoints(a_xy: FloatArray, b_xy: FloatArray, u: FloatArray, w: FloatArray) -> FloatArray:
    """(K, n, 2): per direction pair (``u[k]``, ``w[k]``) and drone, where the line through ``a``
    along ``u`` meets the line through ``b`` along ``w`` (NaN where the two are within ~10 deg)."""
    det = u[:, 0] * (-w[:, 1]) - u[:, 1] * (-w[:, 0])  # solve a + s u = b + t w for s
    det = np.where(np.abs(det) < np.sin(np.radians(10.0)), np.nan, det)
    rhs = b_xy - a_xy  # (n, 2)
    s = (rhs[None, :, 0] * (-w[:, 1, None]) - rhs[None, :, 1] * (-w[:, 0, None])) / det[:, None]  # (K, n)
    out: FloatArray = a_xy[None] + s[..., None] * u[:, None, :]
    return out


def echelon_routes(a_m: FloatArray, b_m: FloatArray, separation_m: float) -> list[FloatArray]:
    """The waypoints ``r`` ((n, 3), at a's heights) of the echelon routes a -> r -> b, shortest
    first (the sum of each leg's longest flight), up to ``MAX_STRETCH`` x the direct route."""
    a_xy, b_xy = a_m[:, :2], b_m[:, :2]
    direct = float(np.max(np.linalg.norm(b_xy - a_xy, axis=1)))
    us, ws = spread_directions(a_xy, separation_m), spread_directions(b_xy, separation_m)
    if us.size == 0 or ws.size == 0:
        return []
    iu, iw = np.meshgrid(np.arange(len(us)), np.arange(len(ws)), indexing="ij")
    r = echelon_waypoints(a_xy, b_xy, us[iu.ravel()], ws[iw.ravel()])  # (K, n, 2)
    # each leg lasts as long as its longest drone's flight
    length = (np.max(np.linalg.norm(r - a_xy[None], axis=2), axis=1)
              + np.max(np.linalg.norm(b_xy[None] - r, axis=2), axis=1))
    keep = np.isfinite(length) & (length <= MAX_STRETCH * max(direct, 1e-9))
    out = []
    for k in np.flatnonzero(keep)[np.argsort(length[keep], kind="stable")]:
        wp = a_m.copy()
        wp[:, :2] = r[k]
        out.append(wp)
    return out


def heading_xy(positions_m: FloatArray, *, at_end: bool, min_move_m: float = 1.0) -> FloatArray | None:
    """Unit mean heading of the formation ((n, N, 3)) as it leaves its first sample (or reaches
    its last): from the first sample at which every drone has moved ``min_move_m``; None if none has."""
    p = positions_m[:, ::-1, :2] if at_end else positions_m[:, :, :2]
    window = 512
    while True:  # the formation is moving within a few seconds: look at a growing prefix only
        q = p[:, :window]
        moved = np.min(np.linalg.norm(q - q[:, :1], axis=2), axis=0)
        k = int(np.argmax(moved >= min_move_m))
        if moved[k] >= min_move_m:
            break
        if window >= p.shape[1]:
            return None
        window *= 4
    d = np.mean(p[:, k] - p[:, 0], axis=0)
    if at_end:
        d = -d
    norm = float(np.linalg.norm(d))
    return d / norm if norm > 0.0 else None

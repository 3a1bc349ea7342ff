"""numba kernel of the time law's later rounds: the first round's detours carried over to the
resampled samples, instead of new bounds and sweeps there.

The first round plans the detours on the leader's own samples, its bounds
:data:`agri_formation.fanout.RESAMPLE_WIDENING_M` wider (each keep-out bound and the
spacing). A resampled sample lies on the leader's polyline between two of its samples
``q`` and ``q + 1`` (at the same fraction of time and of arc length), and its lateral
coordinate is the cubic Hermite interpolant over the leader's time of those of the first
round (slopes by central differences, one-sided at the ends): C1, so a detour's
acceleration at the new samples is what the first round's samples saw (the bumps' own
max, evaluated between their centres, is scalloped by ~0.1 mm, which at 10 ms steps reads
as 1-3 m/s^2). A drone whose four neighbouring samples sit on one lateral coordinate (a
clear lane) keeps it exactly.

The guarantee checks still run on every published sample; a plan that fails one is
planned again the exact way (bounds and sweeps at every round's samples).
"""

# ruff: noqa: PLR0917  (numba kernels take positional arguments only)
from __future__ import annotations

import numpy as np

from agri_common.jit import jit
from agri_common.types import BoolArray, FloatArray


@jit
def hermite_slopes(tau: FloatArray, s0: FloatArray, slopes: FloatArray, moving: BoolArray) -> None:
    """``moving[q]`` where some drone's four samples ``q - 1 .. q + 2`` (those an interpolant on
    ``[q, q + 1]`` reads) are not all equal, and there, at ``q`` and ``q + 1``, each drone's
    ds/dtau by central differences (one-sided at the ends) into ``slopes`` (n, N; the other
    entries are not read)."""
    n, n_lead = s0.shape
    step = np.zeros(n_lead + 2, dtype=np.bool_)  # step[k]: some drone's s0[k - 1] != s0[k]
    for i in range(n):
        row = s0[i]
        for k in range(1, n_lead):
            step[k] |= row[k] != row[k - 1]
    for q in range(n_lead - 1):  # the samples lo .. hi = q - 1 .. q + 2 (clipped) differ somewhere
        moving[q] = (q > 0 and step[q]) or step[q + 1] or (q + 2 < n_lead and step[q + 2])
    moving[n_lead - 1] = False
    for k in range(n_lead):
        if moving[k] or (k > 0 and moving[k - 1]):
            lo, hi = max(k - 1, 0), min(k + 1, n_lead - 1)
            for i in range(n):
                slopes[i, k] = (s0[i, hi] - s0[i, lo]) / (tau[hi] - tau[lo])


@jit
def resampled_kernel(
    tau: FloatArray, s0: FloatArray, slopes: FloatArray, moving: BoolArray, tau_j: FloatArray, xy: FloatArray,
    axis: FloatArray, z: FloatArray, s: FloatArray, pos: FloatArray,
) -> None:
    """Lateral coordinates ``s`` (n, M) and positions ``pos`` (n, M, 3) of the resampled samples
    (leader times ``tau_j``, sorted; positions ``xy``, ``z``; axes ``axis``) from the first
    round's ``s0`` (n, N) over the leader's times ``tau`` (``slopes`` and ``moving`` of
    :func:`hermite_slopes`): ``pos = (xy + s axis, z)``."""
    resampled_lateral_kernel(tau, s0, slopes, moving, tau_j, s)
    for i in range(s0.shape[0]):
        si, pi = s[i], pos[i]
        for j in range(tau_j.shape[0]):
            pi[j, 0] = xy[j, 0] + si[j] * axis[j, 0]
            pi[j, 1] = xy[j, 1] + si[j] * axis[j, 1]
            pi[j, 2] = z[j]


@jit
def resampled_lateral_kernel(
    tau: FloatArray, s0: FloatArray, slopes: FloatArray, moving: BoolArray, tau_j: FloatArray, s: FloatArray,
) -> None:
    """The lateral coordinates ``s`` (n, M) of :func:`resampled_kernel` only."""
    n_lead, n, m = tau.shape[0], s0.shape[0], tau_j.shape[0]
    at = np.empty(m, dtype=np.int64)  # the leader interval of each sample, -1 - q where none moves
    frac = np.empty(m)
    q = 0
    for j in range(m):
        tv = tau_j[j]
        while q + 2 < n_lead and tau[q + 1] <= tv:
            q += 1
        if moving[q]:
            at[j] = q
            frac[j] = min(max((tv - tau[q]) / (tau[q + 1] - tau[q]), 0.0), 1.0)
        else:
            at[j] = -1 - q
    for i in range(n):
        si = s[i]
        for j in range(m):
            q = at[j]
            if q < 0:
                si[j] = s0[i, -1 - q]
                continue
            v, w, f = s0[i, q], s0[i, q + 1], frac[j]
            flat = f == 0.0
            if not flat:
                flat = True
                for k in range(max(q - 1, 0), min(q + 2, n_lead - 1) + 1):
                    if s0[i, k] != v:
                        flat = False
            if flat:
                si[j] = v
            else:
                h = tau[q + 1] - tau[q]
                f2 = f * f
                f3 = f2 * f
                c = ((2.0 * f3 - 3.0 * f2 + 1.0) * v + (f3 - 2.0 * f2 + f) * h * slopes[i, q]
                     + (3.0 * f2 - 2.0 * f3) * w + (f3 - f2) * h * slopes[i, q + 1])
                si[j] = min(max(c, min(v, w)), max(v, w))


@jit
def changing_kernel(s: FloatArray, axis: FloatArray, out: BoolArray) -> None:
    """``out[k]`` (N - 1,) where some drone's lateral coordinate ``s`` (n, N) or the axis
    (N, 2) differs between samples k and k + 1: where a drone's offset from the leader
    ``s u`` can change (:func:`agri_formation.timelaw.kinematics`)."""
    n, m = s.shape
    for k in range(m - 1):
        out[k] = axis[k + 1, 0] != axis[k, 0] or axis[k + 1, 1] != axis[k, 1]
    for i in range(n):
        row = s[i]
        for k in range(m - 1):
            out[k] |= row[k + 1] != row[k]

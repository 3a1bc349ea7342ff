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

from agri_common.jit import jit
from agri_common.types import FloatArray


@jit
def _slope(tau: FloatArray, s: FloatArray, i: int, k: int) -> float:
    """ds/dtau of drone i at leader sample k: central difference, one-sided at the ends."""
    n = tau.shape[0]
    lo, hi = max(k - 1, 0), min(k + 1, n - 1)
    return float((s[i, hi] - s[i, lo]) / (tau[hi] - tau[lo]))


@jit
def resampled_kernel(
    tau: FloatArray, s0: FloatArray, tau_j: FloatArray, xy: FloatArray, axis: FloatArray, z: FloatArray,
    s: FloatArray, pos: FloatArray,
) -> None:
    """Lateral coordinates ``s`` (n, M) and positions ``pos`` (n, M, 3) of the resampled samples
    (leader times ``tau_j``, sorted; positions ``xy``, ``z``; axes ``axis``) from the first
    round's ``s0`` (n, N) over the leader's times ``tau``: ``pos = (xy + s axis, z)``."""
    n_lead, n = tau.shape[0], s0.shape[0]
    q = 0
    for j in range(tau_j.shape[0]):
        tv = tau_j[j]
        while q + 2 < n_lead and tau[q + 1] <= tv:
            q += 1
        lo, hi = max(q - 1, 0), min(q + 2, n_lead - 1)
        h = tau[q + 1] - tau[q]
        f = min(max((tv - tau[q]) / h, 0.0), 1.0)
        f2 = f * f
        f3 = f2 * f
        h00, h10, h01, h11 = 2.0 * f3 - 3.0 * f2 + 1.0, f3 - 2.0 * f2 + f, 3.0 * f2 - 2.0 * f3, f3 - f2
        for i in range(n):
            v = s0[i, q]
            flat = True
            for k in range(lo, hi + 1):
                if s0[i, k] != v:
                    flat = False
            if flat or f == 0.0:
                s[i, j] = v
            else:
                w = s0[i, q + 1]
                c = h00 * v + h10 * h * _slope(tau, s0, i, q) + h01 * w + h11 * h * _slope(tau, s0, i, q + 1)
                s[i, j] = min(max(c, min(v, w)), max(v, w))
            pos[i, j, 0] = xy[j, 0] + s[i, j] * axis[j, 0]
            pos[i, j, 1] = xy[j, 1] + s[i, j] * axis[j, 1]
            pos[i, j, 2] = z[j]

"""numba kernel of the simple cascaded PD hover-and-track law (holds, benchmarks),
for every drone at once; re-exported as :func:`agri_sim.kernels.hover_track`."""

from __future__ import annotations

import math

import numpy as np

from agri_common.jit import jit_fast as njit
from agri_common.types import FloatArray

TWO_PI = 2.0 * math.pi
"""A full turn (rad)."""

@njit
def hover_track(  # noqa: PLR0917 - numba kernels take positional arrays
    x: FloatArray, landed: np.ndarray, ref: FloatArray, gains: FloatArray, P: FloatArray, out: FloatArray,
    att_sp: FloatArray,
) -> None:  # pragma: no cover - numba
    """Simple cascaded PD hover-and-track law for every drone, into ``out`` (n, 5)
    (thrust, moments, valve) and ``att_sp`` (n, 3) (roll, pitch, yaw set-points).

    ``ref`` (n, 7): position (m), velocity feed-forward (m/s), yaw (rad), ENU.
    ``gains`` (10,): kp_xy, kd_xy, kp_z, kd_z, kp_att, kd_att, kp_yaw, kd_yaw,
    max_tilt_rad, max_climb_acc_mps2. A landed drone whose reference is not above
    it gets zero thrust (it stays on the ground). Spray is always off.
    """
    n = x.shape[0]
    g = P[13]
    for i in range(n):
        ex, ey, ez = ref[i, 0] - x[i, 0], ref[i, 1] - x[i, 1], ref[i, 2] - x[i, 2]
        out[i, 4] = 0.0
        att_sp[i, 0] = 0.0
        att_sp[i, 1] = 0.0
        att_sp[i, 2] = ref[i, 6]
        if landed[i] and ez <= 0.05:
            for a in range(4):
                out[i, a] = 0.0
            continue
        ax = gains[0] * ex + gains[1] * (ref[i, 3] - x[i, 3])
        ay = gains[0] * ey + gains[1] * (ref[i, 4] - x[i, 4])
        az = gains[2] * ez + gains[3] * (ref[i, 5] - x[i, 5])
        az = min(max(az, -gains[9]), gains[9])
        azt = az + g
        ah = math.sqrt(ax * ax + ay * ay)
        ah_max = azt * math.tan(gains[8])
        if ah > ah_max:
            ax *= ah_max / ah
            ay *= ah_max / ah
        liquid = max(x[i, 12], 0.0) * P[1]
        m = P[0] + liquid
        out[i, 0] = m * math.sqrt(ax * ax + ay * ay + azt * azt)
        psi = x[i, 8]
        fwd = ax * math.cos(psi) + ay * math.sin(psi)
        theta_d = math.atan2(fwd, azt)
        phi_d = math.atan2(ax * math.sin(psi) - ay * math.cos(psi), math.sqrt(fwd * fwd + azt * azt))
        att_sp[i, 0] = phi_d
        att_sp[i, 1] = theta_d
        eyaw = (ref[i, 6] - psi + math.pi) % TWO_PI - math.pi
        out[i, 1] = (P[2] + liquid * P[5]) * (gains[4] * (phi_d - x[i, 6]) - gains[5] * x[i, 9])
        out[i, 2] = (P[3] + liquid * P[6]) * (gains[4] * (theta_d - x[i, 7]) - gains[5] * x[i, 10])
        out[i, 3] = (P[4] + liquid * P[7]) * (gains[6] * eyaw - gains[7] * x[i, 11])

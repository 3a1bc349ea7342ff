"""The fan-out's :class:`~agri_common.trajectory.Trajectory` objects, validated once for the fleet.

``Trajectory(...)`` validates its arrays on construction (finite, shapes, strictly
increasing time), which is the right contract for outside callers. The fan-out builds
``n`` trajectories that share one time vector, one yaw and one phase array, so here
every array is checked once for all drones (the same checks, one pass each), and the
trajectories are then filled in as ``Trajectory.__post_init__`` leaves them (contiguous,
read-only arrays, no lookup tables yet). A field of ``Trajectory`` that this module does
not know makes it fall back to the public constructor.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from agri_common.jit import jit
from agri_common.trajectory import Trajectory
from agri_common.types import BoolArray, FloatArray, UInt8Array
from agri_formation.errors import FormationError

_FIELDS = ("t_s", "position_m", "velocity_mps", "acceleration_mps2", "yaw_rad", "yaw_rate_radps", "spray", "phase",
           "drone_id", "plan_id", "_lookup")


_EXPONENT = np.uint64(0x7FF0000000000000)
"""The exponent bits of a float64: all set for inf and NaN only."""


@jit
def all_finite_kernel(x: FloatArray) -> bool:
    """Whether every value of the flat array ``x`` is finite: no value has all exponent bits
    set (an integer test without exits, which vectorises)."""
    bits = x.view(np.uint64)
    bad = False
    for q in range(bits.shape[0]):
        bad |= (bits[q] & _EXPONENT) == _EXPONENT
    return not bad


@jit
def increasing_kernel(t: FloatArray) -> bool:
    """Whether ``t`` strictly increases (``np.all(np.diff(t) > 0)``)."""
    for q in range(1, t.shape[0]):  # noqa: SIM110 (a numba loop)
        if not t[q] - t[q - 1] > 0.0:
            return False
    return True


def fleet_trajectories(
    t_s: FloatArray, positions_m: FloatArray, velocity_mps: FloatArray, acceleration_mps2: FloatArray, *,
    yaw_rad: FloatArray, yaw_rate_radps: FloatArray, spray: BoolArray, phase: UInt8Array, plan_id: int,
) -> tuple[Trajectory, ...]:
    """One trajectory per drone (``positions_m`` etc. (n, N, 3), ``spray`` (n, N); the rest (N,)),
    equal to ``Trajectory(t_s=t_s, position_m=positions_m[i], ..., drone_id=i, plan_id=plan_id)``.

    Raises:
        FormationError: an array is not finite, has the wrong shape, or time does not increase.
    """
    n = positions_m.shape[0]
    if tuple(f.name for f in dataclasses.fields(Trajectory)) != _FIELDS:
        return tuple(Trajectory(t_s=t_s, position_m=positions_m[i], velocity_mps=velocity_mps[i],
                                acceleration_mps2=acceleration_mps2[i], yaw_rad=yaw_rad, yaw_rate_radps=yaw_rate_radps,
                                spray=spray[i], phase=phase, drone_id=i, plan_id=plan_id) for i in range(n))
    t = np.ascontiguousarray(t_s, dtype=np.float64)
    m = t.shape[0]
    floats = {"t_s": t}
    for name, a in (("position_m", positions_m), ("velocity_mps", velocity_mps),
                    ("acceleration_mps2", acceleration_mps2)):
        floats[name] = np.ascontiguousarray(a, dtype=np.float64)
        if floats[name].shape != (n, m, 3):
            raise FormationError(f"{name} has shape {floats[name].shape}, not ({n}, {m}, 3)")
    for name, a in (("yaw_rad", yaw_rad), ("yaw_rate_radps", yaw_rate_radps)):
        floats[name] = np.ascontiguousarray(a, dtype=np.float64)
        if floats[name].shape != (m,):
            raise FormationError(f"{name} has shape {floats[name].shape}, not ({m},)")
    if m == 0:
        raise FormationError("the fan-out produced no samples")
    for name, a in floats.items():
        if not all_finite_kernel(a.reshape(-1)):
            raise FormationError(f"the fan-out's {name} contains NaN or inf")
    if not increasing_kernel(t):
        raise FormationError("the fan-out's time does not strictly increase")
    flags = np.ascontiguousarray(spray, dtype=np.bool_)
    ph = np.ascontiguousarray(phase, dtype=np.uint8)
    if flags.shape != (n, m) or ph.shape != (m,):
        raise FormationError(f"spray {flags.shape} and phase {ph.shape} do not match ({n}, {m})")
    for arr in (*floats.values(), flags, ph):
        arr.setflags(write=False)
    out = []
    for i in range(n):
        traj = object.__new__(Trajectory)
        values = {"t_s": t, "position_m": floats["position_m"][i], "velocity_mps": floats["velocity_mps"][i],
                  "acceleration_mps2": floats["acceleration_mps2"][i], "yaw_rad": floats["yaw_rad"],
                  "yaw_rate_radps": floats["yaw_rate_radps"], "spray": flags[i], "phase": ph, "drone_id": i,
                  "plan_id": plan_id, "_lookup": None}
        for name in _FIELDS:
            object.__setattr__(traj, name, values[name])
        out.append(traj)
    return tuple(out)

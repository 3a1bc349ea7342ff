"""Frame conventions between ROS (ENU world, FLU body) and MAVLink (NED world, FRD body).

This module is the only place where NED/FRD appears. Both frame changes are
permutation/reflection matrices that are their own inverse:

- ``ENU_TO_NED``: world x_north = y_east-axis component, y_east = x, z_down = -z_up;
- ``FLU_TO_FRD``: body x forward kept, y left -> right and z up -> down flip sign.

A rotation R_enu_flu (body FLU -> world ENU) becomes
R_ned_frd = ENU_TO_NED @ R_enu_flu @ FLU_TO_FRD. In ZYX Euler angles that is
roll_frd = roll_flu, pitch_frd = -pitch_flu, yaw_ned = pi/2 - yaw_enu.
MAVLink quaternions are ordered (w, x, y, z); scipy's are (x, y, z, w).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.spatial.transform import Rotation

from agri_common.types import FloatArray

ENU_TO_NED: FloatArray = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
"""Maps an ENU world vector to NED (x_ned = y_enu, y_ned = x_enu, z_ned = -z_enu)."""
NED_TO_ENU: FloatArray = ENU_TO_NED.T.copy()
"""Inverse of ENU_TO_NED (the same matrix)."""
FLU_TO_FRD: FloatArray = np.diag([1.0, -1.0, -1.0])
"""Maps a FLU body vector to FRD."""
FRD_TO_FLU: FloatArray = FLU_TO_FRD.T.copy()
"""Inverse of FLU_TO_FRD (the same matrix)."""

for _m in (ENU_TO_NED, NED_TO_ENU, FLU_TO_FRD, FRD_TO_FLU):
    _m.setflags(write=False)


def _wrap_pi(a_rad: float) -> float:
    return math.atan2(math.sin(a_rad), math.cos(a_rad))


def enu_to_ned(v_enu: FloatArray) -> FloatArray:
    """ENU world vector (position m, velocity m/s, acceleration m/s^2) to NED."""
    return ENU_TO_NED @ np.asarray(v_enu, dtype=np.float64)


def ned_to_enu(v_ned: FloatArray) -> FloatArray:
    """NED world vector to ENU."""
    return NED_TO_ENU @ np.asarray(v_ned, dtype=np.float64)


def flu_to_frd(v_flu: FloatArray) -> FloatArray:
    """FLU body vector (rates rad/s, moments N m) to FRD."""
    return FLU_TO_FRD @ np.asarray(v_flu, dtype=np.float64)


def frd_to_flu(v_frd: FloatArray) -> FloatArray:
    """FRD body vector to FLU."""
    return FRD_TO_FLU @ np.asarray(v_frd, dtype=np.float64)


def yaw_enu_to_ned(yaw_enu_rad: float) -> float:
    """Heading counter-clockwise from east (ENU) to clockwise from north (NED), in (-pi, pi]."""
    return _wrap_pi(math.pi / 2.0 - yaw_enu_rad)


def yaw_ned_to_enu(yaw_ned_rad: float) -> float:
    """Heading clockwise from north (NED) to counter-clockwise from east (ENU)."""
    return _wrap_pi(math.pi / 2.0 - yaw_ned_rad)


def euler_enu_to_ned(rpy_enu_rad: FloatArray) -> FloatArray:
    """ZYX Euler (roll, pitch, yaw) of FLU w.r.t. ENU to ZYX Euler of FRD w.r.t. NED (rad)."""
    r, p, y = (float(a) for a in rpy_enu_rad)
    return np.array([r, -p, yaw_enu_to_ned(y)])


def euler_ned_to_enu(rpy_ned_rad: FloatArray) -> FloatArray:
    """ZYX Euler of FRD w.r.t. NED to ZYX Euler of FLU w.r.t. ENU (rad)."""
    r, p, y = (float(a) for a in rpy_ned_rad)
    return np.array([r, -p, yaw_ned_to_enu(y)])


def rotation_enu_to_ned(r_enu_flu: FloatArray) -> FloatArray:
    """Rotation matrix body FLU -> world ENU to body FRD -> world NED."""
    return ENU_TO_NED @ np.asarray(r_enu_flu, dtype=np.float64) @ FLU_TO_FRD


def rotation_ned_to_enu(r_ned_frd: FloatArray) -> FloatArray:
    """Rotation matrix body FRD -> world NED to body FLU -> world ENU."""
    return NED_TO_ENU @ np.asarray(r_ned_frd, dtype=np.float64) @ FRD_TO_FLU


def euler_to_quaternion_wxyz(rpy_rad: FloatArray) -> FloatArray:
    """ZYX Euler (roll, pitch, yaw) to a unit quaternion (w, x, y, z), same frames."""
    r, p, y = (float(a) for a in rpy_rad)
    x, yq, z, w = Rotation.from_euler("ZYX", [y, p, r]).as_quat()
    q = np.array([w, x, yq, z])
    return q if q[0] >= 0.0 else -q


def quaternion_wxyz_to_euler(q_wxyz: FloatArray) -> FloatArray:
    """Unit quaternion (w, x, y, z) to ZYX Euler (roll, pitch, yaw), same frames (rad)."""
    w, x, y, z = (float(a) for a in q_wxyz)
    yaw, pitch, roll = Rotation.from_quat([x, y, z, w]).as_euler("ZYX")
    return np.array([roll, pitch, yaw])


def _map_quaternion(q_wxyz: FloatArray, change: Callable[[FloatArray], FloatArray]) -> FloatArray:
    """Apply a frame change given on rotation matrices to a (w, x, y, z) quaternion (w >= 0 out)."""
    w, x, y, z = (float(a) for a in q_wxyz)
    r = Rotation.from_quat([x, y, z, w]).as_matrix()
    xq, yq, zq, wq = Rotation.from_matrix(change(r)).as_quat()
    q = np.array([wq, xq, yq, zq])
    return q if q[0] >= 0.0 else -q


def quaternion_enu_to_ned(q_enu_flu_wxyz: FloatArray) -> FloatArray:
    """Attitude quaternion of FLU w.r.t. ENU to that of FRD w.r.t. NED (w, x, y, z)."""
    return _map_quaternion(q_enu_flu_wxyz, rotation_enu_to_ned)


def quaternion_ned_to_enu(q_ned_frd_wxyz: FloatArray) -> FloatArray:
    """Attitude quaternion of FRD w.r.t. NED to that of FLU w.r.t. ENU (w, x, y, z)."""
    return _map_quaternion(q_ned_frd_wxyz, rotation_ned_to_enu)

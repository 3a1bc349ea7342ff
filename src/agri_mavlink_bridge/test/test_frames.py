"""ENU/NED and FLU/FRD round trips of position, velocity, attitude (quaternion and Euler)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from agri_mavlink_bridge import frames as fr

finite = st.floats(min_value=-1e4, max_value=1e4, allow_nan=False)
vec3 = st.tuples(finite, finite, finite).map(np.array)
angles = st.tuples(st.floats(-3.0, 3.0), st.floats(-1.5, 1.5), st.floats(-3.1, 3.1)).map(np.array)


def _matrix(rpy: np.ndarray) -> np.ndarray:
    return Rotation.from_euler("ZYX", [rpy[2], rpy[1], rpy[0]]).as_matrix()


def test_named_constants_are_the_documented_axis_maps() -> None:
    east_north_up = np.array([1.0, 2.0, 3.0])
    assert np.array_equal(fr.enu_to_ned(east_north_up), [2.0, 1.0, -3.0])
    assert np.array_equal(fr.flu_to_frd(np.array([1.0, 2.0, 3.0])), [1.0, -2.0, -3.0])
    for m in (fr.ENU_TO_NED, fr.FLU_TO_FRD):
        assert np.allclose(m @ m, np.eye(3))
        assert not m.flags.writeable


@given(vec3)
def test_vector_round_trips(v: np.ndarray) -> None:
    assert np.allclose(fr.ned_to_enu(fr.enu_to_ned(v)), v)
    assert np.allclose(fr.frd_to_flu(fr.flu_to_frd(v)), v)


@given(angles)
@settings(max_examples=200)
def test_euler_conversion_matches_the_rotation_matrices(rpy_enu: np.ndarray) -> None:
    rpy_ned = fr.euler_enu_to_ned(rpy_enu)
    assert np.allclose(_matrix(rpy_ned), fr.rotation_enu_to_ned(_matrix(rpy_enu)), atol=1e-9)
    back = fr.euler_ned_to_enu(rpy_ned)
    assert np.allclose(_matrix(back), _matrix(rpy_enu), atol=1e-9)


@given(angles)
@settings(max_examples=200)
def test_quaternion_round_trips(rpy_enu: np.ndarray) -> None:
    q_enu = fr.euler_to_quaternion_wxyz(rpy_enu)
    assert math.isclose(float(np.linalg.norm(q_enu)), 1.0, rel_tol=1e-12)
    q_ned = fr.quaternion_enu_to_ned(q_enu)
    assert np.allclose(fr.quaternion_ned_to_enu(q_ned), q_enu, atol=1e-9)
    # the NED quaternion is the NED Euler attitude
    assert np.allclose(_matrix(fr.quaternion_wxyz_to_euler(q_ned)), _matrix(fr.euler_enu_to_ned(rpy_enu)),
                       atol=1e-9)


def test_heading_conventions() -> None:
    # facing north: ENU yaw pi/2, NED yaw 0; facing east: ENU 0, NED pi/2
    assert math.isclose(fr.yaw_enu_to_ned(math.pi / 2), 0.0, abs_tol=1e-12)
    assert math.isclose(fr.yaw_enu_to_ned(0.0), math.pi / 2)
    assert math.isclose(fr.yaw_ned_to_enu(fr.yaw_enu_to_ned(2.5)), 2.5)


def test_nose_up_pitch_flips_sign() -> None:
    # FLU pitch +0.1 (about +y = left): nose goes down; in FRD (about +y = right) it is -0.1.
    body_x_world = _matrix(np.array([0.0, 0.1, 0.0])) @ np.array([1.0, 0.0, 0.0])
    assert body_x_world[2] < 0.0
    assert math.isclose(fr.euler_enu_to_ned(np.array([0.0, 0.1, 0.0]))[1], -0.1)


def test_reference_tlog_pitch_target_reads_as_pitch_down_5_degrees() -> None:
    q = np.array([0.99905, 0.0000187, -0.04362, 0.00043])  # SET_ATTITUDE_TARGET of the tlog (NED/FRD)
    rpy_ned = fr.quaternion_wxyz_to_euler(q / np.linalg.norm(q))
    assert math.isclose(math.degrees(rpy_ned[1]), -5.0, abs_tol=0.01)
    assert math.isclose(math.degrees(fr.euler_ned_to_enu(rpy_ned)[1]), 5.0, abs_tol=0.01)

"""The descent kernel (:mod:`agri_formation.section_descent`) against the Python reference on
windows where one spray run holds two detours (its own stamp shared, taken from the initial
stamps) and where a drone's row holds passes far apart."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_common.field import field_from_dict
from agri_formation import section
from agri_formation.section import section_control


def _dip(x: np.ndarray, lane: np.ndarray, centre: tuple[float, float], r: float) -> None:
    """The lane dips below the circle of radius ``r`` around ``centre``."""
    near = np.abs(x - centre[0]) < r
    lane[near] = np.minimum(lane[near], centre[1] - np.sqrt(r * r - (x[near] - centre[0]) ** 2))


@settings(max_examples=15, deadline=None)
@given(st.floats(8.0, 16.0), st.floats(26.0, 36.0), st.floats(0.6, 1.4), st.floats(0.5, 0.95), st.booleans())
def test_two_detours_in_one_run_give_the_reference_flags(p1: float, p2: float, radius: float, fraction: float,
                                                         gap: bool) -> None:
    # Two poles near lane 39 (lanes 33, 39, 45): the middle drone dips below both within one
    # spray run (or, with ``gap``, with its valve off between them: two runs).
    obstacles = [{"name": "p", "center": [p1, 40.0], "radius_m": radius},
                 {"name": "q", "center": [p2, 39.5], "radius_m": radius}]
    fld = field_from_dict({"name": "poles", "keepout_margin_m": 1.0, "boundary": [[0, 30], [44, 30], [44, 48], [0, 48]],
                           "obstacles": obstacles})
    x = np.arange(-6.0, 50.0, 0.05)
    r = radius + 1.25
    lanes = [np.full_like(x, 33.0), np.full_like(x, 39.0), np.full_like(x, 45.0)]
    _dip(x, lanes[1], (p1, 40.0), r)
    _dip(x, lanes[1], (p2, 39.5), r)
    xy = np.stack([np.stack([x, lane], 1) for lane in lanes])
    spray = np.ones(xy.shape[:2], dtype=np.bool_)
    spray[:, x > 47.0] = False
    if gap:
        spray[1, np.abs(x - 0.5 * (p1 + p2)) < 0.5] = False
    detour = np.abs(xy[..., 1] - np.array([33.0, 39.0, 45.0])[:, None]) > 1e-3
    kernel = section_control(fld, xy, spray, detour, radius_m=3.0, min_new_fraction=fraction)
    window_flags = section.window_flags
    try:
        section.window_flags = section.window_reference
        reference = section_control(fld, xy, spray, detour, radius_m=3.0, min_new_fraction=fraction)
    finally:
        section.window_flags = window_flags
    np.testing.assert_array_equal(kernel, reference)

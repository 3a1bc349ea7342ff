"""The fan-out's trajectories, validated once for the fleet, equal the public constructor's."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from agri_common.trajectory import Trajectory
from agri_formation.errors import FormationError
from agri_formation.publish import fleet_trajectories


def _arrays(n: int = 3, m: int = 50) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(4)
    t = np.arange(m) * 0.01
    pos, vel, acc = (rng.normal(size=(n, m, 3)) for _ in range(3))
    yaw, rate = rng.normal(size=m), rng.normal(size=m)
    spray = rng.random((n, m)) > 0.5
    phase = rng.integers(0, 6, m).astype(np.uint8)
    return t, pos, vel, acc, yaw, rate, spray, phase


def test_equal_to_the_public_constructor() -> None:
    t, pos, vel, acc, yaw, rate, spray, phase = _arrays()
    ref = [Trajectory(t_s=t.copy(), position_m=pos[i].copy(), velocity_mps=vel[i].copy(),
                      acceleration_mps2=acc[i].copy(), yaw_rad=yaw.copy(), yaw_rate_radps=rate.copy(),
                      spray=spray[i].copy(), phase=phase.copy(), drone_id=i, plan_id=7) for i in range(3)]
    got = fleet_trajectories(t, pos, vel, acc, yaw_rad=yaw, yaw_rate_radps=rate, spray=spray, phase=phase, plan_id=7)
    assert len(got) == 3
    for a, b in zip(got, ref, strict=True):
        for f in dataclasses.fields(Trajectory):
            va, vb = getattr(a, f.name), getattr(b, f.name)
            if isinstance(vb, np.ndarray):
                assert va.dtype == vb.dtype
                assert np.array_equal(va, vb)
                assert not va.flags.writeable
                assert va.flags.c_contiguous
            else:
                assert va == vb
        pa, pb = a.sample(0.123), b.sample(0.123)
        assert np.array_equal(pa.position_m, pb.position_m)
        assert np.array_equal(pa.velocity_mps, pb.velocity_mps)
        assert (pa.spray, pa.phase) == (pb.spray, pb.phase)


@pytest.mark.parametrize("what", ["nan_position", "inf_acc", "nan_time", "time_not_increasing", "nan_yaw_rate"])
def test_bad_arrays_are_refused(what: str) -> None:
    t, pos, vel, acc, yaw, rate, spray, phase = _arrays()
    if what == "nan_position":
        pos[1, 10, 2] = np.nan
    elif what == "inf_acc":
        acc[2, 49, 0] = np.inf
    elif what == "nan_time":
        t[3] = np.nan
    elif what == "time_not_increasing":
        t[20] = t[19]
    else:
        rate[0] = np.nan
    with pytest.raises(FormationError):
        fleet_trajectories(t, pos, vel, acc, yaw_rad=yaw, yaw_rate_radps=rate, spray=spray, phase=phase, plan_id=0)


def test_wrong_shapes_are_refused() -> None:
    t, pos, vel, acc, yaw, rate, spray, phase = _arrays()
    with pytest.raises(FormationError):
        fleet_trajectories(t, pos, vel[:, :-1], acc, yaw_rad=yaw, yaw_rate_radps=rate, spray=spray, phase=phase,
                           plan_id=0)
    with pytest.raises(FormationError):
        fleet_trajectories(t, pos, vel, acc, yaw_rad=yaw, yaw_rate_radps=rate, spray=spray[:, :-1], phase=phase,
                           plan_id=0)

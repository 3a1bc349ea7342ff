"""Gain and parameter validation."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from agri_smc_controller import smc_laws as laws
from agri_smc_controller.config import ControllerLimits, Method, PidGains, SmcConfig, SmcGains, Switching
from agri_smc_controller.errors import ControllerConfigError
from agri_smc_controller.params import PARAMETERS, build_settings
from agri_smc_controller.pid import PidController
from agri_smc_controller.smc import pack_smc_params

STRICT_GAINS = ("c1", "k1", "k2", "c2", "k3", "k4", "eta1_mps2", "eta2_radps2", "phi1_mps", "phi2_radps", "eps",
                "approach_speed_mps")


def test_defaults_are_table_1() -> None:
    g = SmcGains()
    assert (g.c1, g.k1, g.k2, g.c2, g.k3, g.k4) == (8.0, 6.0, 10.0, 9.0, 5.0, 12.0)


@pytest.mark.parametrize("name", STRICT_GAINS)
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf])
def test_non_positive_gain_is_an_error_naming_it(name: str, value: float) -> None:
    with pytest.raises(ControllerConfigError, match=name):
        SmcGains(**{name: value})


@pytest.mark.parametrize("name", ["d_v_mps2", "d_omega_radps2"])
def test_disturbance_bounds_may_be_zero_not_negative(name: str) -> None:
    assert getattr(SmcGains(**{name: 0.0}), name) == 0.0
    with pytest.raises(ControllerConfigError, match=name):
        SmcGains(**{name: -0.1})


@pytest.mark.parametrize("name", [f.name for f in dataclasses.fields(PidGains)])
def test_pid_gains_must_be_positive(name: str) -> None:
    with pytest.raises(ControllerConfigError, match=name):
        PidGains(**{name: 0.0})


def test_limits_validation() -> None:
    with pytest.raises(ControllerConfigError, match="max_tilt_rad"):
        ControllerLimits(max_tilt_rad=math.pi / 2)
    with pytest.raises(ControllerConfigError, match="min_thrust_n"):
        ControllerLimits(min_thrust_n=900.0, max_thrust_n=800.0)
    with pytest.raises(ControllerConfigError, match="max_moment_nm"):
        ControllerLimits(max_moment_nm=(100.0, 0.0, 30.0))


@settings(deadline=None)
@given(st.lists(st.floats(0.01, 100.0), min_size=6, max_size=6), st.sampled_from(list(Switching)))
def test_positive_gains_pack_in_place(values: list[float], switching: Switching) -> None:
    c1, k1, k2, c2, k3, k4 = values
    prm = pack_smc_params(SmcConfig(gains=SmcGains(c1=c1, k1=k1, k2=k2, c2=c2, k3=k3, k4=k4), switching=switching))
    assert np.array_equal(prm[[laws.P_C1, laws.P_K1, laws.P_K2, laws.P_C2, laws.P_K3, laws.P_K4]], values)
    assert prm[laws.P_USE_SAT] == (1.0 if switching is Switching.SAT else 0.0)
    assert not prm.flags.writeable


def test_parameters_defaults_build_table_1_smc() -> None:
    s = build_settings({})
    assert s.method is Method.SMC
    assert s.smc.switching is Switching.SAT
    assert s.smc.gains == SmcGains()
    assert s.runtime.lockstep
    assert s.runtime.require_reference
    assert math.isclose(s.smc.limits.max_tilt_rad, math.radians(35.0))
    assert len({p.name for p in PARAMETERS}) == len(PARAMETERS)


@pytest.mark.parametrize(("values", "needle"), [
    ({"method": "adat"}, "method"), ({"switching": "tanh"}, "switching"), ({"c1": -8.0}, "c1"),
    ({"k4": 0.0}, "k4"), ({"max_tilt_deg": 95.0}, "max_tilt_deg"), ({"status_rate_hz": 0.0}, "status_rate_hz"),
    ({"k2": "ten"}, "k2"), ({"gain_c1": 8.0}, "unknown"), ({"state_timeout_s": -1.0}, "state_timeout_s"),
    ({"pid_kp_xy": 0.0}, "pid_kp_xy"), ({"pid_ki_rate": float("nan")}, "pid_ki_rate"), ({"pid_kd_z": "x"}, "pid_kd_z"),
])
def test_bad_parameters_are_rejected_with_the_name(values: dict[str, object], needle: str) -> None:
    with pytest.raises(ControllerConfigError, match=needle):
        build_settings(values)  # type: ignore[arg-type]


def test_parameters_select_method_and_switching() -> None:
    s = build_settings({"method": "pid", "switching": "sgn", "c2": 4.0})
    assert s.method is Method.PID
    assert s.smc.switching is Switching.SGN
    assert s.smc.gains.c2 == 4.0
    assert type(s.make_controller()).__name__ == "PidController"


def test_pid_gains_are_parameters_defaulting_to_the_baseline() -> None:
    assert build_settings({}).pid.gains == PidGains()
    s = build_settings({"method": "pid", "pid_kp_xy": 2.5, "pid_kp_rate": 20.0})
    assert s.pid.gains == dataclasses.replace(PidGains(), kp_xy=2.5, kp_rate=20.0)
    ctrl = s.make_controller()
    assert isinstance(ctrl, PidController)
    assert ctrl.config.gains.kp_xy == 2.5

"""BridgeConfig validation and the mode tables."""

from __future__ import annotations

import pytest

from agri_mavlink_bridge.config import Autopilot, BridgeConfig, SetpointMode, SprayActuator
from agri_mavlink_bridge.errors import BridgeConfigError
from agri_mavlink_bridge.modes import custom_mode_of, mode_name, set_mode_params


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"setpoint_rate_hz": 5.0}, "setpoint_rate_hz"),
    ({"autopilot": "inav"}, "autopilot"),
    ({"setpoint_mode": "rates"}, "setpoint_mode"),
    ({"target_system": 0}, "target_system"),
    ({"hover_thrust": 1.2}, "hover_thrust"),
    ({"spray_channel": 0}, "spray_channel"),
    ({"spray_pwm_on_us": 3000}, "spray_pwm_on_us"),
    ({"heartbeat_timeout_s": 0.5}, "heartbeat_timeout_s"),
    ({"connection_url": " "}, "connection_url"),
    ({"retry_min_s": 5.0, "retry_max_s": 1.0}, "retry_max_s"),
    ({"guided_mode": "GUIDED_NOGPS"}, "GUIDED_NOGPS takes only attitude targets"),  # position targets ignored
])
def test_invalid_values_are_rejected_with_their_name(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(BridgeConfigError, match=match):
        BridgeConfig(**kwargs)  # type: ignore[arg-type]


def test_guided_nogps_with_attitude_targets_is_accepted() -> None:
    assert BridgeConfig(guided_mode="GUIDED_NOGPS", setpoint_mode="attitude").guided_mode == "GUIDED_NOGPS"  # type: ignore[arg-type]


def test_strings_become_enums() -> None:
    c = BridgeConfig(autopilot="PX4", setpoint_mode="attitude", spray_actuator="relay", spray_channel=0)  # type: ignore[arg-type]
    assert c.autopilot is Autopilot.PX4
    assert c.setpoint_mode is SetpointMode.ATTITUDE
    assert c.spray_actuator is SprayActuator.RELAY
    assert c.setpoint_period_s == pytest.approx(1.0 / c.setpoint_rate_hz)
    assert c.setpoint_rate_hz == 50.0  # the usual rate over a serial or UDP link


def test_mode_tables() -> None:
    assert custom_mode_of(Autopilot.ARDUPILOT, "guided") == 4
    assert custom_mode_of(Autopilot.ARDUPILOT, "LAND") == 9
    assert set_mode_params(Autopilot.ARDUPILOT, "GUIDED") == (1.0, 4.0, 0.0)
    offboard = custom_mode_of(Autopilot.PX4, "OFFBOARD")
    assert offboard == 6 << 16
    assert mode_name(Autopilot.PX4, 0x9D, offboard) == "OFFBOARD"
    assert mode_name(Autopilot.ARDUPILOT, 0x59, 4) == "GUIDED"
    with pytest.raises(BridgeConfigError, match="unknown ArduCopter mode"):
        custom_mode_of(Autopilot.ARDUPILOT, "WARP")


def test_shipped_parameter_file_is_valid_and_complete() -> None:
    from pathlib import Path

    import yaml

    from agri_mavlink_bridge.bridge_params import NODE_ONLY, PARAMETER_DESCRIPTIONS

    path = Path(__file__).resolve().parents[1] / "config" / "bridge.yaml"
    params = yaml.safe_load(path.read_text())["/**"]["ros__parameters"]
    assert set(params) == set(PARAMETER_DESCRIPTIONS)
    config = BridgeConfig(**{k: v for k, v in params.items() if k not in NODE_ONLY})
    assert config.setpoint_rate_hz >= 10.0
    assert config.key_file == ""

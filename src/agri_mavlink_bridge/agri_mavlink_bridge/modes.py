"""Flight-mode names <-> HEARTBEAT custom_mode for ArduPilot Copter and PX4.

Copter numbers come from pymavlink's ``mode_mapping_acm`` (number -> name) (ArduCopter's
``Mode::Number``: STABILIZE 0, GUIDED 4, RTL 6, LAND 9, GUIDED_NOGPS 20, ...).
PX4 packs main mode in bits 16-23 and sub mode in bits 24-31 of custom_mode
(``px4_map``; OFFBOARD is main mode 6).
"""

from __future__ import annotations

from pymavlink import mavutil

from agri_mavlink_bridge.config import Autopilot
from agri_mavlink_bridge.errors import BridgeConfigError

MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 0x01
MAV_MODE_FLAG_GUIDED_ENABLED = 0x08
MAV_MODE_FLAG_STABILIZE_ENABLED = 0x10
MAV_MODE_FLAG_MANUAL_INPUT_ENABLED = 0x40
MAV_MODE_FLAG_SAFETY_ARMED = 0x80

COPTER_MODE_NAMES: dict[int, str] = {int(k): str(v) for k, v in mavutil.mode_mapping_acm.items()}
COPTER_MODES: dict[str, int] = {v: k for k, v in COPTER_MODE_NAMES.items()}


def px4_custom_mode(main_mode: int, sub_mode: int) -> int:
    """PX4 custom_mode of a (main, sub) mode pair."""
    return (int(main_mode) << 16) | (int(sub_mode) << 24)


def custom_mode_of(autopilot: Autopilot, name: str) -> int:
    """custom_mode for a mode name (raises BridgeConfigError naming the known modes)."""
    key = name.strip().upper()
    if autopilot is Autopilot.ARDUPILOT:
        if key not in COPTER_MODES:
            raise BridgeConfigError(f"unknown ArduCopter mode {name!r} (known: {', '.join(sorted(COPTER_MODES))})")
        return COPTER_MODES[key]
    px4 = mavutil.px4_map
    if key not in px4:
        raise BridgeConfigError(f"unknown PX4 mode {name!r} (known: {', '.join(sorted(px4))})")
    _, main, sub = px4[key]
    return px4_custom_mode(main, sub)


def set_mode_params(autopilot: Autopilot, name: str) -> tuple[float, float, float]:
    """(param1, param2, param3) of MAV_CMD_DO_SET_MODE for a mode name."""
    key = name.strip().upper()
    if autopilot is Autopilot.ARDUPILOT:
        return float(MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(custom_mode_of(autopilot, key)), 0.0
    if key not in mavutil.px4_map:
        custom_mode_of(autopilot, key)
    base, main, sub = mavutil.px4_map[key]
    return float(base), float(main), float(sub)


def mode_name(autopilot: Autopilot, base_mode: int, custom_mode: int) -> str:
    """Name of the mode a HEARTBEAT reports ("UNKNOWN(n)" when not in the table)."""
    if not base_mode & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return "UNKNOWN"
    if autopilot is Autopilot.ARDUPILOT:
        return COPTER_MODE_NAMES.get(int(custom_mode), f"UNKNOWN({int(custom_mode)})")
    return str(mavutil.interpret_px4_mode(int(base_mode), int(custom_mode)))

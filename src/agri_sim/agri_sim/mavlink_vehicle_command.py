"""COMMAND_LONG, parameters and the POSITION_TARGET_LOCAL_NED echo of the simulated ArduCopter.

Results as ArduCopter 4.6 gives them (``shared/reference/arducopter-guided.md``):
SET_MESSAGE_INTERVAL ACCEPTED; ARM FAILED with "Arm: ..." lines before the EKF
is ready; DO_SET_MODE ACCEPTED or FAILED ("No such mode N", N cut to uint8);
NAV_TAKEOFF ACCEPTED in GUIDED when armed and landed; NAV_LAND and
RETURN_TO_LAUNCH switch mode; an unknown command UNSUPPORTED. Every ACK goes
to the sender with progress and result_param2 zero.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from agri_mavlink_bridge.frames import enu_to_ned

if TYPE_CHECKING:
    from agri_sim.mavlink_vehicle_autopilot import CopterAutopilot

MAV_RESULT_ACCEPTED, MAV_RESULT_DENIED, MAV_RESULT_UNSUPPORTED, MAV_RESULT_FAILED = 0, 2, 3, 4
CMD_SET_MESSAGE_INTERVAL = 511
CMD_ARM_DISARM = 400
CMD_DO_SET_MODE = 176
CMD_NAV_TAKEOFF = 22
CMD_NAV_LAND = 21
CMD_NAV_RTL = 20
CMD_DO_SET_SERVO = 183
CMD_DO_SET_RELAY = 181
CMD_REQUEST_MESSAGE = 512
CMD_DO_FENCE_ENABLE = 207
MSG_GPS_GLOBAL_ORIGIN = 49
FORCE_ARM_MAGIC = 21196
ECHO_MASK_POS = 0x0DF8
ECHO_MASK_VELACCEL = 0x0C07
ECHO_MASK_POSVELACCEL = 0x0C00


class CommandHandler:
    """Answers the ground station's commands for one :class:`CopterAutopilot`."""

    def __init__(self, ap: CopterAutopilot) -> None:
        self.ap = ap

    def ack(self, command: int, result: int) -> None:
        """COMMAND_ACK to the ground station that sent the command."""
        sysid, compid = self.ap.gcs
        self.ap.send(self.ap.enc.command_ack_encode(command, result, 0, 0, sysid, compid))

    def command_long(self, msg: Any, now_s: float) -> None:
        """Dispatch one COMMAND_LONG and ACK it."""
        ap = self.ap
        cmd = int(msg.command)
        if cmd == CMD_SET_MESSAGE_INTERVAL:
            ok = ap.streams.set_interval_us(int(msg.param1), float(msg.param2))
            self.ack(cmd, MAV_RESULT_ACCEPTED if ok else MAV_RESULT_FAILED)
        elif cmd == CMD_ARM_DISARM:
            self._arm_disarm(msg, now_s)
        elif cmd == CMD_DO_SET_MODE:
            mode = int(msg.param2) & 0xFF
            ok, why = ap.set_mode(mode, now_s) if int(msg.param1) & 1 else (False, "custom mode flag not set")
            self.ack(cmd, MAV_RESULT_ACCEPTED if ok else MAV_RESULT_FAILED)
            if not ok:
                ap.text(4, why)
        elif cmd == CMD_NAV_TAKEOFF:
            self._takeoff(msg, now_s)
        elif cmd in (CMD_NAV_LAND, CMD_NAV_RTL):
            ok, why = ap.set_mode(9 if cmd == CMD_NAV_LAND else 6, now_s)
            self.ack(cmd, MAV_RESULT_ACCEPTED if ok else MAV_RESULT_FAILED)
            if not ok:
                ap.text(4, why)
        elif cmd in (CMD_DO_SET_SERVO, CMD_DO_SET_RELAY):
            self._spray(cmd, msg)
        elif cmd == CMD_DO_FENCE_ENABLE:
            self.ack(cmd, MAV_RESULT_ACCEPTED if ap.fence.on_enable(float(msg.param1)) else MAV_RESULT_FAILED)
        elif cmd == CMD_REQUEST_MESSAGE and int(msg.param1) == MSG_GPS_GLOBAL_ORIGIN:
            # ArduPilot accepts it; GPS_GLOBAL_ORIGIN goes out only once the EKF has an origin
            self.ack(cmd, MAV_RESULT_ACCEPTED)
            if now_s >= ap.config.boot.home_s:
                ap.send(ap.origin_message(now_s))
        else:
            self.ack(cmd, MAV_RESULT_UNSUPPORTED)

    def _arm_disarm(self, msg: Any, now_s: float) -> None:
        ap = self.ap
        forced = round(float(msg.param2)) == FORCE_ARM_MAGIC
        if float(msg.param1) >= 0.5:
            if ap.armed:
                self.ack(CMD_ARM_DISARM, MAV_RESULT_ACCEPTED)
                return
            failures = [] if forced and ap.ready(now_s) else ap.arm_failures(now_s)
            if failures:
                for line in failures:
                    ap.text(2, f"Arm: {line}")
                self.ack(CMD_ARM_DISARM, MAV_RESULT_FAILED)
                return
            ap.arm(now_s)
            self.ack(CMD_ARM_DISARM, MAV_RESULT_ACCEPTED)
            return
        if ap.armed and not ap.land_complete and not forced:
            ap.text(2, "Disarm: vehicle is flying")
            self.ack(CMD_ARM_DISARM, MAV_RESULT_FAILED)
            return
        if ap.armed:
            ap.disarm(now_s)
        self.ack(CMD_ARM_DISARM, MAV_RESULT_ACCEPTED)

    def _takeoff(self, msg: Any, now_s: float) -> None:
        ap = self.ap
        alt = float(msg.param7)
        ok = ap.mode == 4 and ap.armed and ap.land_complete and math.isfinite(alt) and alt > 0.0
        if ok:
            ap.start_takeoff(alt, now_s)
        self.ack(CMD_NAV_TAKEOFF, MAV_RESULT_ACCEPTED if ok else MAV_RESULT_FAILED)

    def _spray(self, cmd: int, msg: Any) -> None:
        ap = self.ap
        channel = int(msg.param1)
        if channel != ap.config.spray_channel:
            self.ack(cmd, MAV_RESULT_ACCEPTED)  # another output: accepted, no effect in the sim
            return
        if cmd == CMD_DO_SET_SERVO and ap.config.spray_channel_function != 0:
            self.ack(cmd, MAV_RESULT_FAILED)  # the channel belongs to a function: ArduPilot will not override it
            return
        if cmd == CMD_DO_SET_SERVO:
            ap.spray_on = float(msg.param2) >= ap.config.spray_pwm_threshold_us
        else:
            ap.spray_on = float(msg.param2) >= 0.5
        self.ack(cmd, MAV_RESULT_ACCEPTED)

    def param(self, msg: Any) -> None:
        """PARAM_REQUEST_READ (by name) and PARAM_SET: reply PARAM_VALUE; unknown names are ignored."""
        ap = self.ap
        name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode("ascii", "replace")
        name = name.rstrip("\x00")
        if name not in ap.params:
            return
        if msg.get_type() == "PARAM_SET":
            value = float(msg.param_value)
            old = ap.params[name]
            ap.params[name] = value
            try:
                ap.copter_params()
                ap.param_generation += 1
            except ValueError:
                ap.params[name] = old
        ap.send(ap.param_value(name))

    def position_target_echo(self, now_s: float) -> Any:
        """POSITION_TARGET_LOCAL_NED while the GUIDED position controller runs (else None)."""
        from agri_sim.mavlink_vehicle_autopilot import GUIDED
        from agri_sim.mavlink_vehicle_guided import Submode

        ap = self.ap
        if ap.mode != GUIDED or ap.submode in (Submode.ANGLE, Submode.NONE):
            return None
        t = ap.target(now_s)
        p = enu_to_ned(t.position_m - ap.local_origin_enu_m)
        v, a = enu_to_ned(t.velocity_mps), enu_to_ned(t.acceleration_mps2)
        if ap.submode is Submode.TAKEOFF or not ap.armed:
            mask, p = ECHO_MASK_POS, p * 0.0
        elif ap.submode is Submode.POS:
            mask = ECHO_MASK_POS
        elif ap.submode is Submode.VELACCEL:
            mask = ECHO_MASK_VELACCEL
            if ap.braking:  # GUID_TIMEOUT passed: the echo shows the zeroed velocity target
                v = v * 0.0
        else:
            mask = ECHO_MASK_POSVELACCEL
        yaw = 0.0 if math.isnan(t.yaw_rad) else float(math.pi / 2 - t.yaw_rad)
        return ap.enc.position_target_local_ned_encode(
            int(now_s * 1000) & 0xFFFFFFFF, 1, mask, *(float(x) for x in p), *(float(x) for x in v),
            *(float(x) for x in a), yaw, 0.0)

"""bridge_node's ROS parameters: each one's description, which may change while running, and which
belong to the node rather than to :class:`agri_mavlink_bridge.config.BridgeConfig` (ROS-free data; the
node declares one parameter per entry, typed by its default)."""

from __future__ import annotations

LIVE = ("setpoint_rate_hz", "setpoint_lead_s", "hover_thrust")
"""Parameters that may change while running; the others are fixed at start (rejected on set)."""
NODE_ONLY = frozenset({"drone_id", "fence_field_file"})
"""Parameters of the node itself, not of :class:`BridgeConfig`."""

PARAMETER_DESCRIPTIONS: dict[str, str] = {
    "drone_id": "0-based drone index written into DroneState.drone_id",
    "connection_url": "pymavlink URL of the flight controller: udpin:/udpout:HOST:PORT, tcp:HOST:PORT, /dev/tty...",
    "target_system": "MAVLink system id of the vehicle (1..255)",
    "target_component": "MAVLink component id of the autopilot (1 = MAV_COMP_ID_AUTOPILOT1)",
    "source_system": "our MAVLink system id (255: ground station)",
    "source_component": "our MAVLink component id (190: MAV_COMP_ID_MISSIONPLANNER)",
    "autopilot": "ardupilot (Copter GUIDED / GUIDED_NOGPS) or px4 (OFFBOARD)",
    "setpoint_mode": "attitude (SET_ATTITUDE_TARGET from the SMC command) or position (SET_POSITION_TARGET_LOCAL_NED "
                     "from the reference)",
    "setpoint_rate_hz": "setpoint stream rate (Hz, >= 10; 50 as over a serial or UDP link)",
    "setpoint_lead_s": "position mode: sample the reference this far ahead (s); < 0: the measured one-way latency "
                       "(half the TIMESYNC round trip)",
    "timesync_period_s": "period of the TIMESYNC requests that measure the link latency (s)",
    "hover_thrust": "normalised thrust [0, 1] at hover: thrust = hover_thrust * T / (m g)",
    "mass_kg": "vehicle mass used to normalise the SMC collective thrust (kg)",
    "spray_actuator": "servo (MAV_CMD_DO_SET_SERVO) or relay (MAV_CMD_DO_SET_RELAY)",
    "spray_channel": "servo output channel (1..32) or relay instance (0..32) of the spray valve",
    "spray_pwm_on_us": "servo PWM that opens the valve (us)",
    "spray_pwm_off_us": "servo PWM that closes the valve (us)",
    "key_file": "MAVLink 2 signing key file (32 raw bytes or 64 hex characters); empty: no signing",
    "link_id": "MAVLink 2 signing link id (0..255)",
    "command_timeout_s": "no command for longer: hold and spray off (s)",
    "heartbeat_timeout_s": "no HEARTBEAT for longer: link lost (s)",
    "ack_timeout_s": "how long a service waits for COMMAND_ACK (s)",
    "connect_timeout_s": "no HEARTBEAT this long after opening: report the vehicle unreachable and reopen (s)",
    "retry_min_s": "first reconnection backoff (s), doubling up to retry_max_s",
    "retry_max_s": "longest reconnection backoff (s)",
    "telemetry_rate_hz": "LOCAL_POSITION_NED / ATTITUDE rate requested by SET_MESSAGE_INTERVAL (Hz)",
    "guided_mode": "the mode setpoints are flown in (ArduPilot GUIDED or GUIDED_NOGPS, PX4 OFFBOARD)",
    "auto_start": "simulated fleets only: GUIDED, arm, take off to the reference, fly it and land on its own",
    "field_origin_lat_deg": "WGS84 latitude of the field frame's origin (deg; the field file's origin); NaN: the "
                            "vehicle's local frame is the field's (simulation). Set: positions are moved by the "
                            "vehicle's EKF origin (GPS_GLOBAL_ORIGIN), and nothing flies until it is known",
    "field_origin_lon_deg": "WGS84 longitude of the field frame's origin (deg); set with field_origin_lat_deg",
    "fence_field_file": "field file (YAML or GeoJSON, with a WGS84 origin or field_origin_* set): upload a fence made "
                        "from it and each reference (agri_mavlink_bridge.fence) and fly nothing before the vehicle "
                        "holds it; '': no fence",
    "wait_for_fleet_start": "stream no reference until /fleet/start (mission_node's start barrier); 'ready' once at "
                            "the take-off height (auto_start's or the operator's take-off): one clock for the fleet",
}

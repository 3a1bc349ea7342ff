# bridge_node parameters for one drone (start it under /drone_<i>, e.g.
#   ./agri run agri_mavlink_bridge bridge_node --ros-args -r __ns:=/drone_0 --params-file <this file>).
# The wildcard applies to every namespace. Values are the defaults unless said.
/**:
  ros__parameters:
    drone_id: 0
    connection_url: "udpout:127.0.0.1:14560"   # mavlink_vehicle drone 0; a real aircraft: udpin:0.0.0.0:14550, tcp:, /dev/ttyUSB0
    target_system: 1
    target_component: 1
    source_system: 255                           # ground station, as QGroundControl / MAVProxy
    source_component: 190
    autopilot: "ardupilot"                       # or "px4" (OFFBOARD)
    setpoint_mode: "position"                    # or "attitude" (SMC attitude + normalised thrust)
    setpoint_rate_hz: 50.0                       # >= 10; 50 Hz as over a serial or UDP link
    setpoint_lead_s: -1.0                        # reference sampled ahead by this (s); < 0: measured one-way latency
    timesync_period_s: 1.0                       # TIMESYNC requests (link latency)
    hover_thrust: 0.5                            # normalised thrust at hover (MOT_THST_HOVER)
    mass_kg: 40.0                                # take-off mass (16 L tank full)
    spray_actuator: "servo"                      # or "relay"
    spray_channel: 9
    spray_pwm_on_us: 1900
    spray_pwm_off_us: 1100
    key_file: ""                                 # path of a 32-byte signing key; the key itself never goes here
    link_id: 0
    command_timeout_s: 0.5
    heartbeat_timeout_s: 1.5
    ack_timeout_s: 1.5
    connect_timeout_s: 5.0
    retry_min_s: 0.5
    retry_max_s: 8.0
    telemetry_rate_hz: 50.0
    guided_mode: "GUIDED"                        # ArduPilot GUIDED / GUIDED_NOGPS, PX4 OFFBOARD
    auto_start: false                            # simulated fleets only: GUIDED, arm, take off, fly, land by itself
    field_origin_lat_deg: .nan                   # the field frame's WGS84 origin (deg); .nan: the vehicle's frame is the
    field_origin_lon_deg: .nan                   #   field's (simulation); the fleet sets them for real aircraft
    fence_field_file: ""                         # field file of the fence uploaded per reference; "": no fence
    wait_for_fleet_start: false                  # stream no reference before /fleet/start (fleet.sh sets it true)

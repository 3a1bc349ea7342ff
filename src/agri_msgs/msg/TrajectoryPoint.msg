# One sample of a reference trajectory.
# Frame: ENU world frame ("map"), x east, y north, z up. Units: SI.

# Phase constants (same values as MissionStatus phases).
uint8 PHASE_IDLE=0
uint8 PHASE_TAKEOFF=1
uint8 PHASE_TRANSIT=2
uint8 PHASE_SPRAY=3
uint8 PHASE_TURN=4
uint8 PHASE_RETURN=5
uint8 PHASE_LANDING=6

builtin_interfaces/Duration time_from_start  # time since the trajectory start (s, ns)
geometry_msgs/Point position                 # ENU position (m)
geometry_msgs/Vector3 velocity               # ENU velocity (m/s)
geometry_msgs/Vector3 acceleration           # ENU acceleration (m/s^2)
float64 yaw                                  # heading, ENU, counter-clockwise from +x (rad)
float64 yaw_rate                             # d(yaw)/dt (rad/s)
bool spray                                   # spray valve set-point at this sample
uint8 phase                                  # mission phase of this sample (PHASE_*)

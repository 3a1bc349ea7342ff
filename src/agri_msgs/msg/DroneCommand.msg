# Control command for one drone. ENU world frame, FLU body frame, SI units.
std_msgs/Header header
uint32 drone_id              # 0-based drone index
uint64 step                  # lockstep index of the state this command answers
geometry_msgs/Vector3 thrust_world       # desired thrust vector in ENU (N), gravity not subtracted
float64 collective_thrust    # thrust along body +z (N)
geometry_msgs/Vector3 moment_body        # body moments about FLU x, y, z (N m)
geometry_msgs/Vector3 attitude_setpoint  # roll, pitch, yaw set-point, ZYX Euler (rad)
bool spray                   # spray valve command
bool hold                    # controller requests a hold (no valid reference or stale state)

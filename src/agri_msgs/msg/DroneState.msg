# Full state of one drone. ENU world frame, FLU body frame, SI units.
std_msgs/Header header       # stamp: state time (sim time under /clock); frame_id "map"
uint32 drone_id              # 0-based drone index
uint64 step                  # lockstep control-step index this state belongs to (0 when not in lockstep)
geometry_msgs/Point position             # ENU position (m)
geometry_msgs/Vector3 velocity           # ENU velocity (m/s)
geometry_msgs/Vector3 attitude           # roll (x), pitch (y), yaw (z): ZYX Euler angles, body FLU w.r.t. ENU (rad)
geometry_msgs/Vector3 angular_velocity   # body rates p, q, r about FLU axes (rad/s)
float64 mass_kg              # current total mass, payload included (kg)
float64 tank_l               # liquid left in the tank (L)
bool spraying                # spray valve actually open
bool armed
string mode                  # flight mode, e.g. "SIM", "GUIDED", "OFFBOARD", "HOLD", "LANDED"
bool link_ok                 # telemetry link / heartbeat healthy
bool healthy                 # vehicle reports no fault
bool holding                 # vehicle is in a failsafe hold (no fresh command)
bool landed                  # on the ground

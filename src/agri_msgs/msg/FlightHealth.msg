# One drone's bridge to mission_node's fleet hold supervisor (/drone_<i>/flight_health,
# 2 Hz and on every change of ``flying``).
std_msgs/Header header
uint32 drone_id
bool flying        # streaming its reference (link up, positions fresh, no failsafe hold, the vehicle
                   # taking setpoints), or done with it (landing, landed)
bool link_ok       # HEARTBEAT and position telemetry fresh
float64 rejoin_lag_s  # in a fleet hold: how many reference seconds the drone stopped behind its reference
                      # (it waits where it is for the fleet to rewind to it); 0 when it is at its reference

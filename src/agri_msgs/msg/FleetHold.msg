# The fleet's hold history (mission_node's fleet supervisor; /fleet/hold, latched).
# Every drone's reference runs on one clock (agri_common.fleet_clock): the rate is 1 in
# flight, ramps to 0 from each hold instant and back to 1 from each resume instant, so
# all drones stop and go on together and keep the plan's separation at equal reference time.
std_msgs/Header header                  # stamp: when this history was published
builtin_interfaces/Time[] instants      # event times, in order (wall time in MAVLink backends)
bool[] holds                            # per instant: true = hold, false = resume
float64[] rewinds_s                     # per instant (or empty): > 0 on a hold of a stopped fleet: run the
                                        # reference back by this many reference seconds (a drone rejoins
                                        # where it stopped)
float64 ramp_s                          # seconds for a full rate change (1 -> 0 or 0 -> 1)
string reason                           # why the last hold began

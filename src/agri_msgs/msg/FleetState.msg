# The states of every drone at one control step, in one message (lockstep transport).
std_msgs/Header header
uint64 step                  # lockstep control-step index
DroneState[] drones          # ordered by drone_id

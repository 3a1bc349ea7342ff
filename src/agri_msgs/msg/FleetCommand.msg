# Commands for several drones at one control step, in one message (lockstep transport).
std_msgs/Header header
uint64 step
DroneCommand[] commands

# A time-parameterised reference trajectory for one drone (or the formation leader).
# header.frame_id is the ENU world frame ("map"); header.stamp is the time of
# the first point (time_from_start = 0).
std_msgs/Header header
uint32 drone_id              # 0-based drone index; the leader trajectory uses LEADER_ID
uint32 LEADER_ID=4294967295
uint64 plan_id               # increases with every new plan; followers' references carry the leader's plan_id
TrajectoryPoint[] points     # strictly increasing time_from_start

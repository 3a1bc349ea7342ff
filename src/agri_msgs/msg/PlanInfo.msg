# Summary of one planning run, published by the planner.
std_msgs/Header header
uint64 plan_id
string method                # "apf", "apf_classic" or "astar"
float64 planning_time_s      # wall time of the whole leader plan, time law included (s)
float64 path_length_m
float64 duration_s           # duration of the leader trajectory (s)
bool reached                 # every route target reached
string message               # empty on success, else the error

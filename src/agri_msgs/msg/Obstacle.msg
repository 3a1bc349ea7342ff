# A circular (vertical cylinder) obstacle. ENU world frame.
string name
geometry_msgs/Point center   # ENU centre of the obstacle's footprint (m); z ignored
float64 radius_m             # physical radius R0 (m)
float64 keepout_radius_m     # R0 plus the safety margin every drone must keep (m)

# A field to spray. ENU local frame (header.frame_id "map"), metres.
std_msgs/Header header
geometry_msgs/Polygon boundary           # closed boundary, vertices in order (last != first)
Obstacle[] obstacles
geometry_msgs/Polygon[] no_spray_zones
float64 origin_lat_deg       # WGS84 geodetic origin of the local frame (NaN when unknown)
float64 origin_lon_deg
float64 origin_alt_m

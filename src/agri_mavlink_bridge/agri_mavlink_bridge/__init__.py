"""MAVLink 2 bridge between agri_msgs and ArduPilot Copter / PX4 flight controllers."""

cmake_minimum_required(VERSION 3.16)
project(agri_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TrajectoryPoint.msg"
  "msg/Trajectory.msg"
  "msg/DroneState.msg"
  "msg/DroneCommand.msg"
  "msg/FleetState.msg"
  "msg/FleetCommand.msg"
  "msg/Obstacle.msg"
  "msg/Field.msg"
  "msg/MissionStatus.msg"
  "msg/PlanInfo.msg"
  "msg/FleetHold.msg"
  "msg/FlightHealth.msg"
  "srv/SetMode.srv"
  "srv/Takeoff.srv"
  "srv/Trigger.srv"
  "srv/ReleaseDrone.srv"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>agri_analysis</name>
  <version>0.1.0</version>
  <description>Bag replay, metrics and the mission report (Table 2 reproduction).</description>
  <maintainer email="maintainers@agri-swarm.invalid">agri-swarm maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>agri_common</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>agri_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>agri_planner</exec_depend>
  <exec_depend>agri_formation</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

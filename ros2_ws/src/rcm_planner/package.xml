<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rcm_planner</name>
  <version>0.1.0</version>
  <description>Sampling-based joint-space planning for the KUKA iiwa under a Remote Centre of Motion constraint.</description>
  <maintainer email="maintainers@rcm-planner.org">RCM planner maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcm_node_tools</exec_depend>
  <exec_depend>rcm_msgs</exec_depend>
  <exec_depend>iiwa_needle_description</exec_depend>
  <exec_depend>iiwa_sim</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

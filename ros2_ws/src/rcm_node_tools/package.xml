<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rcm_node_tools</name>
  <version>0.1.0</version>
  <description>What the rcm-planner nodes share: a main loop that stops cleanly on SIGINT / SIGTERM, and refusing to start beside another instance in the same ROS domain.</description>
  <maintainer email="maintainers@rcm-planner.org">RCM planner maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

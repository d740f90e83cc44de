<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>iiwa_needle_description</name>
  <version>0.1.0</version>
  <description>The KUKA LBR iiwa 7 R800 with a needle tool: URDF, named poses, planning problems and their
    scene format, and the MuJoCo model generated from the URDF. Shared by the simulator and the planner;
    no ROS node, no ROS import.</description>
  <maintainer email="maintainers@rcm-planner.org">RCM planner maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

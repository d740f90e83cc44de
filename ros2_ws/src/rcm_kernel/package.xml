<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rcm_kernel</name>
  <version>0.1.0</version>
  <description>Compiled planning kernel of rcm_planner (C++17, nanobind Python bindings): forward kinematics,
    check rows, certified edges, projection, planners, post-processing.</description>
  <maintainer email="maintainers@rcm-planner.org">RCM planner maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>ament_cmake_python</buildtool_depend>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>

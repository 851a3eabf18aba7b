<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>teleop_plants</name>
  <version>0.1.0</version>
  <description>ROS-free models of the robots (1-DOF mass-dampers, n-link planar arms), their observers, operators and environments.</description>
  <maintainer email="maintainers@example.com">Teleop maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-mujoco</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

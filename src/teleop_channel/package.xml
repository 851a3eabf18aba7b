<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>teleop_channel</name>
  <version>0.1.0</version>
  <description>Delayed, lossy communication channel model and its ROS 2 relay node.</description>
  <maintainer email="maintainers@example.com">Teleop maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>teleop_plants</exec_depend>
  <exec_depend>teleop_scenario</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

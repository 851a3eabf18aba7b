<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>teleop_bringup</name>
  <version>0.1.0</version>
  <description>Reference simulator, launcher, MCAP recorder, metrics and views of a run.</description>
  <maintainer email="maintainers@example.com">Teleop maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- python3-mcap: no rosdep key; installed from PyPI by the top-level pyproject.toml -->

  <exec_depend>teleop_bag</exec_depend>
  <exec_depend>teleop_plants</exec_depend>
  <exec_depend>teleop_control</exec_depend>
  <exec_depend>teleop_scenario</exec_depend>
  <exec_depend>teleop_channel</exec_depend>
  <exec_depend>teleop_master</exec_depend>
  <exec_depend>teleop_slave</exec_depend>
  <exec_depend>teleop_runs</exec_depend>
  <exec_depend>python3-foxglove-sdk</exec_depend>
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

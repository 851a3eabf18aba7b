<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>teleop_bag</name>
  <version>0.1.0</version>
  <description>rosbag2-exact MCAP bags without ROS: writer, batch CDR chunks, crash recovery.</description>
  <maintainer email="maintainers@example.com">Teleop maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- python3-mcap: no rosdep key; installed from PyPI by the top-level pyproject.toml -->

  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>teleop_analysis</name>
  <version>0.1.0</version>
  <description>Offline analysis of recorded runs: bag export, report figures, stability checks.</description>
  <maintainer email="maintainers@example.com">Teleop maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- python3-mcap: no rosdep key; installed from PyPI by the top-level pyproject.toml -->
  <!-- python3-mcap-ros2-support: no rosdep key; installed from PyPI by the top-level pyproject.toml -->
  <!-- teleop_analysis.study (teleop-study): dask, distributed, dask-jobqueue, pyarrow, tqdm,
       xxhash;
       installed from PyPI by the top-level pyproject.toml -->

  <exec_depend>teleop_bag</exec_depend>
  <exec_depend>teleop_plants</exec_depend>
  <exec_depend>teleop_control</exec_depend>
  <exec_depend>teleop_scenario</exec_depend>
  <exec_depend>teleop_master</exec_depend>
  <exec_depend>teleop_slave</exec_depend>
  <exec_depend>teleop_runs</exec_depend>
  <exec_depend>teleop_bringup</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-mcap</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

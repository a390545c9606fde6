<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hexfft_interfaces</name>
  <version>0.1.0</version>
  <description>The hexfft contract: topic names, message types, QoS, units, joint names, message/numpy conversions and the configuration lookup.</description>
  <maintainer email="hexfft@example.org">hexfft developers</maintainer>
  <license>Apache-2.0</license>

  <!-- setup.py imports setuptools -->
  <buildtool_depend>python3-setuptools</buildtool_depend>

  <!-- what the modules import (tests/interfaces/test_package_dependencies.py checks it) -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <!-- the tests under tests/ that belong to this package -->
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

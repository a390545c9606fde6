<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hexfft_bringup</name>
  <version>0.1.0</version>
  <description>Fake robot, gait manager, HEXA bridge and the plain-Python bringup of the hexfft graph.</description>
  <maintainer email="hexfft@example.org">hexfft developers</maintainer>
  <license>Apache-2.0</license>

  <!-- setup.py imports setuptools -->
  <buildtool_depend>python3-setuptools</buildtool_depend>

  <!-- what the modules import (tests/interfaces/test_package_dependencies.py checks it) -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>hexfft_interfaces</exec_depend>
  <exec_depend>hexfft_perception</exec_depend>
  <exec_depend>hexfft_cpg</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-websockets</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-mujoco-pip</exec_depend>

  <!-- the tests under tests/ that belong to this package -->
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>sensor_msgs</test_depend>
  <test_depend>geometry_msgs</test_depend>
  <test_depend>python3-mcap-ros2-support-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

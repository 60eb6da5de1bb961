<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>maglev_hardware</name>
  <version>0.1.0</version>
  <description>Hardware boundary: a lifecycle driver for a serial (USB CDC) maglev DAQ and its protocol. Depends on nothing of the simulation or the runner (the device emulator and the HIL runner are in maglev_bringup).</description>
  <maintainer email="maglev@example.com">maglev</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>maglev_msgs</exec_depend>
  <exec_depend>maglev_common</exec_depend>
  <exec_depend>python3-serial</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

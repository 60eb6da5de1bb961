<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>maglev_bringup</name>
  <version>0.1.0</version>
  <description>Scenario runner and the maglev command line interface.</description>
  <maintainer email="maglev@example.com">maglev</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>maglev_msgs</exec_depend>
  <exec_depend>maglev_common</exec_depend>
  <exec_depend>maglev_plant</exec_depend>
  <exec_depend>maglev_sensors</exec_depend>
  <exec_depend>maglev_controllers</exec_depend>
  <exec_depend>maglev_hardware</exec_depend>
  <exec_depend>maglev_firmware</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-psutil</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python-control-pip</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-pandas</exec_depend>
  <exec_depend>python3-numba</exec_depend>

  <!-- mcap (bag recovery), dask/distributed (distributed sweeps) and pyarrow (Parquet export) have
       no rosdep keys: they are imported only by those features and pinned in requirements-python.txt. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>maglev_firmware</name>
  <version>0.1.0</version>
  <description>The maglev DAQ firmware (C11): its portable core, built here for the host as libmaglev_daq.so (the device emulator runs it through ctypes); the STM32F4 image is built with make (docs/firmware.md).</description>
  <maintainer email="maglev@example.com">maglev</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>

<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>nav2_msgs</name>
  <version>1.3.11</version>
  <description>
    The one action of Nav2's nav2_msgs that the uav_planner node serves, ComputePathToPose, with
    Nav2 Jazzy's definition unchanged (same package, type and fields, so a Nav2 client talks to the
    node). Built by uav_planner only where the real nav2_msgs is not installed.
  </description>
  <maintainer email="uav-planner@example.invalid">uav-planner maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>action_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>

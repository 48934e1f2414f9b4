<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>uav_planner</name>
  <version>0.1.0</version>
  <description>UAV path-planning node over terrain with cylindrical threats (uavcore optimizers)</description>
  <maintainer email="uav-planner@example.invalid">uav-planner maintainers</maintainer>
  <license>BSD-3-Clause</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

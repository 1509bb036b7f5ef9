<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>wam_driver_adapter</name>
  <version>0.1.0</version>
  <description>The cell's per-arm interface served over a real WAM driver: Barrett's wam_node, WAM-ROS2 or a bimanual ros2_control cell.</description>
  <maintainer email="maintainers@wam-learning-cell.org">WAM learning cell maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>wam_cell_description</exec_depend>
  <exec_depend>wam_learning_msgs</exec_depend>
  <exec_depend>wam_msgs</exec_depend>
  <exec_depend>wam_srvs</exec_depend>
  <exec_depend>controller_manager_msgs</exec_depend>
  <exec_depend>control_msgs</exec_depend>
  <exec_depend>action_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>wam_bringup</name>
  <version>0.1.0</version>
  <description>Launch files, profiles for the simulated and the real two-WAM cell, and a launcher that needs no ros2 launch.</description>
  <maintainer email="maintainers@wam-learning-cell.org">WAM learning cell maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>wam_dmp_node</exec_depend>
  <exec_depend>wam_sim_bridge</exec_depend>
  <exec_depend>wam_driver_adapter</exec_depend>
  <exec_depend>wam_cell_description</exec_depend>
  <exec_depend>wam_learning_msgs</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

cmake_minimum_required(VERSION 3.8)
project(controller_manager_msgs)

# Interfaces of drivers outside this repository, defined here with their exact upstream
# definitions so that they match on the wire; a lab's own build of the package, sourced after
# this workspace, takes precedence (docs/drivers.md).
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ChainConnection.msg"
  "msg/ControllerState.msg"
  "srv/ListControllers.srv"
  "srv/SwitchController.srv"
  DEPENDENCIES builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

cmake_minimum_required(VERSION 3.8)
project(wam_msgs)

# Interfaces of drivers outside this repository, defined here with their exact upstream
# definitions so that they match on the wire; a lab's own build of the package, sourced after
# this workspace, takes precedence (docs/drivers.md).
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(sensor_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/EndpointState.msg"
  "msg/FtTorques.msg"
  "msg/RTAngularVelocity.msg"
  "msg/RTCartOrientation.msg"
  "msg/RTCartPos.msg"
  "msg/RTCartPose.msg"
  "msg/RTCartPosition.msg"
  "msg/RTCartVel.msg"
  "msg/RTJointPos.msg"
  "msg/RTJointPositions.msg"
  "msg/RTJointVel.msg"
  "msg/RTJointVelocities.msg"
  "msg/RTLinearVelocity.msg"
  "msg/RTLinearandAngularVelocity.msg"
  "msg/RTOrtnPos.msg"
  "msg/RTOrtnVel.msg"
  "msg/RTPose.msg"
  "msg/TactilePressure.msg"
  "msg/TactilePressureArray.msg"
  "srv/CartOrientationMove.srv"
  "srv/CartPoseMove.srv"
  "srv/CartPositionMove.srv"
  "srv/JointMove.srv"
  "srv/VelocityLimit.srv"
  DEPENDENCIES std_msgs geometry_msgs sensor_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

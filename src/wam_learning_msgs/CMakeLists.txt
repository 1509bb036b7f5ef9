cmake_minimum_required(VERSION 3.8)
project(wam_learning_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(trajectory_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "action/LearnEpisode.action"
  "msg/BimanualTrajectory.msg"
  "msg/DmpParameters.msg"
  "msg/EpisodeProgress.msg"
  "msg/EpisodeResult.msg"
  "srv/CancelEpisode.srv"
  "srv/ExecuteRollouts.srv"
  "srv/FitDemonstration.srv"
  "srv/GenerateTrajectory.srv"
  "srv/GetEpisodeStatus.srv"
  "srv/MoveToJoints.srv"
  "srv/StartEpisode.srv"
  "srv/StartRecording.srv"
  DEPENDENCIES builtin_interfaces trajectory_msgs action_msgs
)

# The workspace runs on the ROS 2 wheels of a Python venv: sourcing the overlay puts that
# venv first on PATH, PYTHONPATH and AMENT_PREFIX_PATH, so `source install/setup.bash` suffices.
if(NOT WAM_VENV AND DEFINED ENV{VIRTUAL_ENV})
  set(WAM_VENV "$ENV{VIRTUAL_ENV}")
endif()
if(WAM_VENV)
  ament_environment_hooks("${CMAKE_CURRENT_SOURCE_DIR}/env-hooks/wam_venv.dsv.in")
endif()

ament_export_dependencies(rosidl_default_runtime)
ament_package()

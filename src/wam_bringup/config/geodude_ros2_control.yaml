description: >-
  two real WAMs in one bimanual ros2_control system (joints left_j1..7, right_j1..7 on
  /joint_states; left_arm_position_controller and right_arm_position_controller), its controller
  manager on the robot PC (docs/drivers.md). The driver adapter serves the cell's /<arm>/wam
  interface over it: trajectories as goals of each arm's controller's follow_joint_trajectory action,
  slow trajectories for the moves to each rollout's start, the arm's controller switched off for
  free drive.
nodes:
  driver_adapter:
    package: wam_driver_adapter
    executable: driver_adapter
    parameters:
      driver_interface: geodude_ros2_control
  dmp:
    package: wam_dmp_node
    executable: dmp
  learner:
    package: wam_dmp_node
    executable: learner
    parameters:
      output_dir: episodes
      joint_move_services: [/left/wam/joint_move, /right/wam/joint_move]
      dry_run: false
      start_speed_fraction: 0.1  # real arms: approach the start pose slowly
  recorder:
    package: wam_dmp_node
    executable: recorder
    parameters:
      output_dir: recordings
      topics: [/left/wam/joint_states, /right/wam/joint_states]

description: >-
  two real WAMs, each behind WAM-ROS2's wam_node on its own PC in the namespace /wam_left or
  /wam_right (docs/drivers.md). The driver adapter serves the cell's /<arm>/wam interface over them:
  RTJointPos streamed at 500 Hz within the driver's 0.3 s timeout, with the velocity limits as rate
  limits, joint_move for the moves to each rollout's start, hold_joint_pos for free drive.
nodes:
  driver_adapter:
    package: wam_driver_adapter
    executable: driver_adapter
    parameters:
      driver_interface: wam_ros2
      driver_namespaces: [/wam_left, /wam_right]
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
      topics: [/left/wam/joint_states, /left/wam/pose, /right/wam/joint_states, /right/wam/pose]

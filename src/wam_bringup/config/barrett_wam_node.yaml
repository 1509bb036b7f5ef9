description: >-
  two real WAMs, each behind Barrett's ROS 2 wam_node on its own PC, its absolute names remapped
  into /wam_left and /wam_right (docs/drivers.md). The driver adapter serves the cell's /<arm>/wam
  interface over them: RTJointPositions streamed at 500 Hz within the driver's 0.5 s timeout,
  moveToJointPosition for the moves to each rollout's start, holdJointPosition for free drive.
nodes:
  driver_adapter:
    package: wam_driver_adapter
    executable: driver_adapter
    parameters:
      driver_interface: barrett_wam_node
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

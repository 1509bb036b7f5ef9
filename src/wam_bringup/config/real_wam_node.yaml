description: >-
  real WAMs behind Barrett wam_node-style drivers, one per arm in namespaces /left and /right
  (wam/joint_states, wam/pose, wam_j1..wam_j7); the drivers run on the arms' PCs and are not
  started here. Rollouts go to <ns>/wam/joint_trajectory (trajectory_msgs/JointTrajectory), the
  ros2_control convention the sim bridge serves too; a wam_node without that topic needs its
  trajectory adapter. Rename the namespaces to your drivers' (e.g. /zeus, /slax) with --set.
nodes:
  dmp:
    package: wam_dmp_node
    executable: dmp
  learner:
    package: wam_dmp_node
    executable: learner
    parameters:
      output_dir: episodes
      joint_state_topics: [/left/wam/joint_states, /right/wam/joint_states]
      trajectory_topics: [/left/wam/joint_trajectory, /right/wam/joint_trajectory]
      joint_names_left: [wam_j1, wam_j2, wam_j3, wam_j4, wam_j5, wam_j6, wam_j7]
      joint_names_right: [wam_j1, wam_j2, wam_j3, wam_j4, wam_j5, wam_j6, wam_j7]
      dry_run: false
      start_speed_fraction: 0.1  # real arms: approach the start pose slowly
  recorder:
    package: wam_dmp_node
    executable: recorder
    parameters:
      output_dir: recordings
      topics: [/left/wam/joint_states, /left/wam/pose, /right/wam/joint_states, /right/wam/pose]

description: >-
  real WAMs under a generic ros2_control cell whose joint_trajectory_controllers are named
  left_arm_controller and right_arm_controller: one joint_state_broadcaster publishing both arms
  on /joint_states with prefixed joint names; the learner commands the controllers' topics
  directly, without the driver adapter (no free drive, no watchdog). For the geodude cell use
  geodude_ros2_control.
nodes:
  dmp:
    package: wam_dmp_node
    executable: dmp
  learner:
    package: wam_dmp_node
    executable: learner
    parameters:
      output_dir: episodes
      joint_state_topics: [/joint_states, /joint_states]
      trajectory_topics: [/left_arm_controller/joint_trajectory, /right_arm_controller/joint_trajectory]
      joint_names_left: [left_j1, left_j2, left_j3, left_j4, left_j5, left_j6, left_j7]
      joint_names_right: [right_j1, right_j2, right_j3, right_j4, right_j5, right_j6, right_j7]
      dry_run: false
      start_speed_fraction: 0.1
  recorder:
    package: wam_dmp_node
    executable: recorder
    parameters:
      output_dir: recordings
      topics: [/joint_states]

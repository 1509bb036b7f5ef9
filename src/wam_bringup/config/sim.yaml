description: >-
  two simulated WAMs (PyBullet, headless) with the DMP, learner and recorder nodes, all on the
  bridge's simulated time (/clock): a stalled machine stalls sim time instead of skewing it
nodes:
  sim_bridge:
    package: wam_sim_bridge
    executable: sim_bridge
    parameters:
      publish_rate: 500.0        # joint_states per arm (Hz), as Barrett's wam_node
      physics_rate: 1000.0       # PyBullet steps per second
      gui: false                 # true opens the PyBullet window
      use_sim_clock: true        # the bridge is the clock: /clock from the physics
      realtime_priority: 20      # SCHED_FIFO for the physics loop where allowed (root); else normal
  dmp:
    package: wam_dmp_node
    executable: dmp
    parameters:
      # No clock in the dmp node's work: without use_sim_time it does not wake for every /clock
      # message (a quarter of a slow core in a multi-threaded executor).
      use_sim_time: false
  learner:
    package: wam_dmp_node
    executable: learner
    parameters:
      use_sim_time: true
      output_dir: episodes
      sim_service: /sim_bridge/execute_rollouts
      joint_state_topics: [/left/wam/joint_states, /right/wam/joint_states]
      trajectory_topics: [/left/wam/joint_trajectory, /right/wam/joint_trajectory]
  recorder:
    package: wam_dmp_node
    executable: recorder
    parameters:
      use_sim_time: true
      output_dir: recordings
      topics: [/left/wam/joint_states, /left/wam/pose, /right/wam/joint_states, /right/wam/pose]

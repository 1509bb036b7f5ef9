# Parameters of the sim_bridge node (docs/design.md §9.1, 9.2, 12). Installed to share/wam_sim_bridge/config.
sim_bridge:
  ros__parameters:
    arms: [left, right]
    namespaces: [/left/wam, /right/wam]
    publish_rate: 500.0          # Hz: joint_states / pose per arm and the control loop (libbarrett 500 Hz)
    physics_rate: 1000.0         # Hz: physics steps; publish_rate must divide it
    status_rate: 50.0            # Hz: move_is_done
    use_sim_clock: true          # publish /clock and stamp messages with sim time (false: wall time)
    clock_rate: 100.0            # Hz: /clock (every node of the sim profile runs on it)
    realtime_priority: 0         # SCHED_FIFO priority of the physics loop (1-99, needs root); 0: normal
    max_lag: 0.05                # s: a loop further behind its wall schedule re-anchors it
    gui: false                   # PyBullet GUI instead of DIRECT
    cell_l1: 0.985               # right base in the world (= left base) frame, docs/design.md §3.2
    cell_l2: 0.0
    cell_l3: 0.0
    cell_theta: 0.0
    initial_positions: [0.0, -2.0, 0.0, 3.1, 0.0, 0.0, 0.0]   # 7 (both arms) or 14 values; home within limits
    start_tolerance: 0.05        # rad: max first-point distance from the measured pose (docs/design.md §11)
    home_speed_fraction: 0.5     # go_home peak joint speed as a fraction of the velocity limits
    teacher_force_timeout: 0.1   # s of sim time a teacher_wrench message stays applied
    teacher_max_force: 100.0     # N: teacher forces are clipped to this magnitude
    rollout_worker_process: true # batch rollouts in a child process (keeps the live loop at rate)
    rollout_timeout: 600.0       # s: an execute_rollouts batch taking longer fails

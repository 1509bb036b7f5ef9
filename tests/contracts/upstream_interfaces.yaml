# Upstream facts for the contract tests: the interfaces of the WAM drivers as read from their
# sources (repository, path, commit), written as field tables in rosidl's Python notation. The
# interface packages of this workspace (src/wam_msgs, wam_srvs, control_msgs,
# controller_manager_msgs) must have exactly these fields; a change to either side fails a test.
types:
  control_msgs/action/FollowJointTrajectory:
    driver: geodude_ros2_control
    repository: ros-controls/control_msgs
    path: control_msgs/action/FollowJointTrajectory.action
    commit: 2e31e46d714819e669e2c3645802df9a9ebd1b43
    fields:
      goal:
        trajectory: trajectory_msgs/JointTrajectory
        multi_dof_trajectory: trajectory_msgs/MultiDOFJointTrajectory
        path_tolerance: sequence<control_msgs/JointTolerance>
        component_path_tolerance: sequence<control_msgs/JointComponentTolerance>
        goal_tolerance: sequence<control_msgs/JointTolerance>
        component_goal_tolerance: sequence<control_msgs/JointComponentTolerance>
        goal_time_tolerance: builtin_interfaces/Duration
      result:
        error_code: int32
        error_string: string
      feedback:
        header: std_msgs/Header
        joint_names: sequence<string>
        desired: trajectory_msgs/JointTrajectoryPoint
        actual: trajectory_msgs/JointTrajectoryPoint
        error: trajectory_msgs/JointTrajectoryPoint
        multi_dof_joint_names: sequence<string>
        multi_dof_desired: trajectory_msgs/MultiDOFJointTrajectoryPoint
        multi_dof_actual: trajectory_msgs/MultiDOFJointTrajectoryPoint
        multi_dof_error: trajectory_msgs/MultiDOFJointTrajectoryPoint
  control_msgs/msg/JointComponentTolerance:
    driver: geodude_ros2_control
    repository: ros-controls/control_msgs
    path: control_msgs/msg/JointComponentTolerance.msg
    commit: 2e31e46d714819e669e2c3645802df9a9ebd1b43
    fields:
      joint_name: string
      component: uint16
      position: double
      velocity: double
      acceleration: double
  control_msgs/msg/JointTolerance:
    driver: geodude_ros2_control
    repository: ros-controls/control_msgs
    path: control_msgs/msg/JointTolerance.msg
    commit: 2e31e46d714819e669e2c3645802df9a9ebd1b43
    fields:
      name: string
      position: double
      velocity: double
      acceleration: double
  controller_manager_msgs/msg/ChainConnection:
    driver: geodude_ros2_control
    repository: ros-controls/ros2_control
    path: controller_manager_msgs/msg/ChainConnection.msg
    commit: 0941f73c3c03d4154468c33765d2a3e0bdf721a3
    fields:
      name: string
      reference_interfaces: sequence<string>
  controller_manager_msgs/msg/ControllerState:
    driver: geodude_ros2_control
    repository: ros-controls/ros2_control
    path: controller_manager_msgs/msg/ControllerState.msg
    commit: 0941f73c3c03d4154468c33765d2a3e0bdf721a3
    fields:
      name: string
      state: string
      type: string
      claimed_interfaces: sequence<string>
      required_command_interfaces: sequence<string>
      required_state_interfaces: sequence<string>
      is_chainable: boolean
      is_chained: boolean
      reference_interfaces: sequence<string>
      chain_connections: sequence<controller_manager_msgs/ChainConnection>
  controller_manager_msgs/srv/ListControllers:
    driver: geodude_ros2_control
    repository: ros-controls/ros2_control
    path: controller_manager_msgs/srv/ListControllers.srv
    commit: 0941f73c3c03d4154468c33765d2a3e0bdf721a3
    fields:
      request: {}
      response:
        controller: sequence<controller_manager_msgs/ControllerState>
  controller_manager_msgs/srv/SwitchController:
    driver: geodude_ros2_control
    repository: ros-controls/ros2_control
    path: controller_manager_msgs/srv/SwitchController.srv
    commit: 0941f73c3c03d4154468c33765d2a3e0bdf721a3
    fields:
      request:
        activate_controllers: sequence<string>
        deactivate_controllers: sequence<string>
        start_controllers: sequence<string>
        stop_controllers: sequence<string>
        strictness: int32
        start_asap: boolean
        activate_asap: boolean
        timeout: builtin_interfaces/Duration
      response:
        ok: boolean
  wam_msgs/msg/EndpointState:
    driver: wam_ros2
    repository: UW-Advanced-Robotics-Lab/uwarl-barrett-ros-pkg
    path: wam_msgs/msg/EndpointState.msg
    commit: f53d5e9cce60d866b2c0321b99ab66a9d9ea45ab
    note: the ROS 1 original that WAM-ROS2's CMakeLists lists; its own copy could not be read (confirm against the
      driver's file before a first run)
    fields:
      orientation: geometry_msgs/Quaternion
      positions: sequence<float>
      velocities: sequence<float>
  wam_msgs/msg/FtTorques:
    driver: wam_ros2
    repository: UW-Advanced-Robotics-Lab/uwarl-barrett-ros-pkg
    path: wam_msgs/msg/FtTorques.msg
    commit: f53d5e9cce60d866b2c0321b99ab66a9d9ea45ab
    note: the ROS 1 original that WAM-ROS2's CMakeLists lists; its own copy could not be read (confirm against the
      driver's file before a first run)
    fields:
      torque: sequence<int32>
  wam_msgs/msg/RTAngularVelocity:
    driver: barrett_wam_node
    repository: Task-Intelligent-Robotics-Research-Grp/aist_barrett
    path: wam_msgs/msg/RTAngularVelocity.msg
    commit: 0a4ef33c9b17c377f3fc73cd7d8548e66f1be51b
    fields:
      header: std_msgs/Header
      direction: double[3]
      magnitude: double
  wam_msgs/msg/RTCartOrientation:
    driver: barrett_wam_node
    repository: Task-Intelligent-Robotics-Research-Grp/aist_barrett
    path: wam_msgs/msg/RTCartOrientation.msg
    commit: 0a4ef33c9b17c377f3fc73cd7d8548e66f1be51b
    fields:
      header: std_msgs/Header
      orientation: geometry_msgs/Quaternion
      rate_limits: double[4]
  wam_msgs/msg/RTCartPos:
    driver: wam_ros2
    repository: UW-Advanced-Robotics-Lab/uwarl-barrett-ros-pkg
    path: wam_msgs/msg/RTCartPos.msg
    commit: f53d5e9cce60d866b2c0321b99ab66a9d9ea45ab
    note: the ROS 1 original that WAM-ROS2's CMakeLists lists; its own copy could not be read (confirm against the
      driver's file before a first run)
    fields:
      position: float[3]
      rate_limits: float[3]
  wam_msgs/msg/RTCartPose:
    driver: barrett_wam_node
    repository: Task-Intelligent-Robotics-Research-Grp/aist_barrett
    path: wam_msgs/msg/RTCartPose.msg
    commit: 0a4ef33c9b17c377f3fc73cd7d8548e66f1be51b
    fields:
      header: std_msgs/Header
      point: geometry_msgs/Point
      orientation: geometry_msgs/Quaternion
      position_rate_limits: double[3]
      orientation_rate_limits: double[4]
  wam_msgs/msg/RTCartPosition:
    driver: barrett_wam_node
    repository: Task-Intelligent-Robotics-Research-Grp/aist_barrett
    path: wam_msgs/msg/RTCartPosition.msg
    commit: 0a4ef33c9b17c377f3fc73cd7d8548e66f1be51b
    fields:
      header: std_msgs/Header
      point: geometry_msgs/Point
      rate_limits: double[3]
  wam_msgs/msg/RTCartVel:
    driver: wam_ros2
    repository: UW-Advanced-Robotics-Lab/uwarl-barrett-ros-pkg
    path: wam_msgs/msg/RTCartVel.msg
    commit: f53d5e9cce60d866b2c0321b99ab66a9d9ea45ab
    note: the ROS 1 original that WAM-ROS2's CMakeLists lists; its own copy could not be read (confirm against the
      driver's file before a first run)
    fields:
      direction: float[3]
      magnitude: float
  wam_msgs/msg/RTJointPos:
    driver: wam_ros2
    repository: UW-Advanced-Robotics-Lab/uwarl-barrett-ros-pkg
    path: wam_msgs/msg/RTJointPos.msg
    commit: f53d5e9cce60d866b2c0321b99ab66a9d9ea45ab
    note: the ROS 1 original that WAM-ROS2's CMakeLists lists; its own copy could not be read (confirm against the
      driver's file before a first run)
    fields:
      joints: sequence<float>
      rate_limits: sequence<float>
  wam_msgs/msg/RTJointPositions:
    driver: barrett_wam_node
    repository: Task-Intelligent-Robotics-Research-Grp/aist_barrett
    path: wam_msgs/msg/RTJointPositions.msg
    commit: 0a4ef33c9b17c377f3fc73cd7d8548e66f1be51b
    fields:
      header: std_msgs/Header
      joint_states: sequence<double>
      rate_limits: sequence<double>
  wam_msgs/msg/RTJointVel:
    driver: wam_ros2
    repository: UW-Advanced-Robotics-Lab/uwarl-barrett-ros-pkg
    path: wam_msgs/msg/RTJointVel.msg
    commit: f53d5e9cce60d866b2c0321b99ab66a9d9ea45ab
    note: the ROS 1 original that WAM-ROS2's CMakeLists lists; its own copy could not be read (confirm against the
      driver's file before a first run)
    fields:
      velocities: sequence<float>
  wam_msgs/msg/RTJointVelocities:
    driver: barrett_wam_node
    repository: Task-Intelligent-Robotics-Research-Grp/aist_barrett
    path: wam_msgs/msg/RTJointVelocities.msg
    commit: 0a4ef33c9b17c377f3fc73cd7d8548e66f1be51b
    fields:
      header: std_msgs/Header
      velocities: sequence<double>
  wam_msgs/msg/RTLinearVelocity:
    driver: barrett_wam_node
    repository: Task-Intelligent-Robotics-Research-Grp/aist_barrett
    path: wam_msgs/msg/RTLinearVelocity.msg
    commit: 0a4ef33c9b17c377f3fc73cd7d8548e66f1be51b
    fields:
      header: std_msgs/Header
      direction: double[3]
      magnitude: double
  wam_msgs/msg/RTLinearandAngularVelocity:
    driver: barrett_wam_node
    repository: Task-Intelligent-Robotics-Research-Grp/aist_barrett
    path: wam_msgs/msg/RTLinearandAngularVelocity.msg
    commit: 0a4ef33c9b17c377f3fc73cd7d8548e66f1be51b
    fields:
      header: std_msgs/Header
      linear_velocity_direction: double[3]
      angular_velocity_direction: double[3]
      linear_velocity_magnitude: double
      angular_velocity_magnitude: double
  wam_msgs/msg/RTOrtnPos:
    driver: wam_ros2
    repository: UW-Advanced-Robotics-Lab/uwarl-barrett-ros-pkg
    path: wam_msgs/msg/RTOrtnPos.msg
    commit: f53d5e9cce60d866b2c0321b99ab66a9d9ea45ab
    note: the ROS 1 original that WAM-ROS2's CMakeLists lists; its own copy could not be read (confirm against the
      driver's file before a first run)
    fields:
      orientation: float[4]
      rate_limits: float[4]
  wam_msgs/msg/RTOrtnVel:
    driver: wam_ros2
    repository: UW-Advanced-Robotics-Lab/uwarl-barrett-ros-pkg
    path: wam_msgs/msg/RTOrtnVel.msg
    commit: f53d5e9cce60d866b2c0321b99ab66a9d9ea45ab
    note: the ROS 1 original that WAM-ROS2's CMakeLists lists; its own copy could not be read (confirm against the
      driver's file before a first run)
    fields:
      angular: float[3]
      magnitude: float
  wam_msgs/msg/RTPose:
    driver: wam_ros2
    repository: UW-Advanced-Robotics-Lab/uwarl-barrett-ros-pkg
    path: wam_msgs/msg/RTPose.msg
    commit: f53d5e9cce60d866b2c0321b99ab66a9d9ea45ab
    note: the ROS 1 original that WAM-ROS2's CMakeLists lists; its own copy could not be read (confirm against the
      driver's file before a first run)
    fields:
      position: float[3]
      orientation: float[4]
      pos_rate_limits: float[3]
      ortn_rate_limits: float[4]
  wam_msgs/msg/TactilePressure:
    driver: wam_ros2
    repository: gaolongsen/WAM-ROS2
    path: wam_msgs/msg/TactilePressure.msg
    commit: 403efca9f83be3953bf076d251afd69ed4292412
    fields:
      pressure: sequence<double>
      normalized_pressure: sequence<int32>
  wam_msgs/msg/TactilePressureArray:
    driver: wam_ros2
    repository: gaolongsen/WAM-ROS2
    path: wam_msgs/msg/TactilePressureArray.msg
    commit: 403efca9f83be3953bf076d251afd69ed4292412
    fields:
      tactile_pressures: sequence<wam_msgs/TactilePressure>
  wam_msgs/srv/CartOrientationMove:
    driver: barrett_wam_node
    repository: Task-Intelligent-Robotics-Research-Grp/aist_barrett
    path: wam_msgs/srv/CartOrientationMove.srv
    commit: 0a4ef33c9b17c377f3fc73cd7d8548e66f1be51b
    fields:
      request:
        orientation: geometry_msgs/Quaternion
      response:
        response: boolean
  wam_msgs/srv/CartPoseMove:
    driver: barrett_wam_node
    repository: Task-Intelligent-Robotics-Research-Grp/aist_barrett
    path: wam_msgs/srv/CartPoseMove.srv
    commit: 0a4ef33c9b17c377f3fc73cd7d8548e66f1be51b
    fields:
      request:
        pose: geometry_msgs/Pose
      response:
        response: boolean
  wam_msgs/srv/CartPositionMove:
    driver: barrett_wam_node
    repository: Task-Intelligent-Robotics-Research-Grp/aist_barrett
    path: wam_msgs/srv/CartPositionMove.srv
    commit: 0a4ef33c9b17c377f3fc73cd7d8548e66f1be51b
    fields:
      request:
        position: geometry_msgs/Point
      response:
        response: boolean
  wam_msgs/srv/JointMove:
    driver: barrett_wam_node
    repository: Task-Intelligent-Robotics-Research-Grp/aist_barrett
    path: wam_msgs/srv/JointMove.srv
    commit: 0a4ef33c9b17c377f3fc73cd7d8548e66f1be51b
    fields:
      request:
        joint_state: sensor_msgs/JointState
      response:
        response: boolean
  wam_msgs/srv/VelocityLimit:
    driver: barrett_wam_node
    repository: Task-Intelligent-Robotics-Research-Grp/aist_barrett
    path: wam_msgs/srv/VelocityLimit.srv
    commit: 0a4ef33c9b17c377f3fc73cd7d8548e66f1be51b
    fields:
      request:
        velocity_limit: double
      response: {}
  wam_srvs/srv/BHandFingerPos:
    driver: wam_ros2
    repository: UW-Advanced-Robotics-Lab/uwarl-barrett-ros-pkg
    path: wam_srvs/srv/BHandFingerPos.srv
    commit: f53d5e9cce60d866b2c0321b99ab66a9d9ea45ab
    note: the ROS 1 original that WAM-ROS2's CMakeLists lists; its own copy could not be read (confirm against the
      driver's file before a first run)
    fields:
      request:
        radians: float[3]
      response: {}
  wam_srvs/srv/BHandFingerVel:
    driver: wam_ros2
    repository: UW-Advanced-Robotics-Lab/uwarl-barrett-ros-pkg
    path: wam_srvs/srv/BHandFingerVel.srv
    commit: f53d5e9cce60d866b2c0321b99ab66a9d9ea45ab
    note: the ROS 1 original that WAM-ROS2's CMakeLists lists; its own copy could not be read (confirm against the
      driver's file before a first run)
    fields:
      request:
        velocity: float[3]
      response: {}
  wam_srvs/srv/BHandGraspPos:
    driver: wam_ros2
    repository: UW-Advanced-Robotics-Lab/uwarl-barrett-ros-pkg
    path: wam_srvs/srv/BHandGraspPos.srv
    commit: f53d5e9cce60d866b2c0321b99ab66a9d9ea45ab
    note: the ROS 1 original that WAM-ROS2's CMakeLists lists; its own copy could not be read (confirm against the
      driver's file before a first run)
    fields:
      request:
        radians: float
      response: {}
  wam_srvs/srv/BHandGraspVel:
    driver: wam_ros2
    repository: UW-Advanced-Robotics-Lab/uwarl-barrett-ros-pkg
    path: wam_srvs/srv/BHandGraspVel.srv
    commit: f53d5e9cce60d866b2c0321b99ab66a9d9ea45ab
    note: the ROS 1 original that WAM-ROS2's CMakeLists lists; its own copy could not be read (confirm against the
      driver's file before a first run)
    fields:
      request:
        velocity: float
      response: {}
  wam_srvs/srv/BHandSpreadPos:
    driver: wam_ros2
    repository: UW-Advanced-Robotics-Lab/uwarl-barrett-ros-pkg
    path: wam_srvs/srv/BHandSpreadPos.srv
    commit: f53d5e9cce60d866b2c0321b99ab66a9d9ea45ab
    note: the ROS 1 original that WAM-ROS2's CMakeLists lists; its own copy could not be read (confirm against the
      driver's file before a first run)
    fields:
      request:
        radians: float
      response: {}
  wam_srvs/srv/BHandSpreadVel:
    driver: wam_ros2
    repository: UW-Advanced-Robotics-Lab/uwarl-barrett-ros-pkg
    path: wam_srvs/srv/BHandSpreadVel.srv
    commit: f53d5e9cce60d866b2c0321b99ab66a9d9ea45ab
    note: the ROS 1 original that WAM-ROS2's CMakeLists lists; its own copy could not be read (confirm against the
      driver's file before a first run)
    fields:
      request:
        velocity: float
      response: {}
  wam_srvs/srv/CartPosMove:
    driver: wam_ros2
    repository: gaolongsen/WAM-ROS2
    path: wam_srvs/srv/CartPosMove.srv
    commit: 403efca9f83be3953bf076d251afd69ed4292412
    fields:
      request:
        position: float[3]
      response: {}
  wam_srvs/srv/GravityComp:
    driver: wam_ros2
    repository: UW-Advanced-Robotics-Lab/uwarl-barrett-ros-pkg
    path: wam_srvs/srv/GravityComp.srv
    commit: f53d5e9cce60d866b2c0321b99ab66a9d9ea45ab
    note: the ROS 1 original that WAM-ROS2's CMakeLists lists; its own copy could not be read (confirm against the
      driver's file before a first run)
    fields:
      request:
        gravity: boolean
      response: {}
  wam_srvs/srv/Hold:
    driver: wam_ros2
    repository: UW-Advanced-Robotics-Lab/uwarl-barrett-ros-pkg
    path: wam_srvs/srv/Hold.srv
    commit: f53d5e9cce60d866b2c0321b99ab66a9d9ea45ab
    note: the ROS 1 original that WAM-ROS2's CMakeLists lists; its own copy could not be read (confirm against the
      driver's file before a first run)
    fields:
      request:
        hold: boolean
      response: {}
  wam_srvs/srv/JointMove:
    driver: wam_ros2
    repository: UW-Advanced-Robotics-Lab/uwarl-barrett-ros-pkg
    path: wam_srvs/srv/JointMove.srv
    commit: f53d5e9cce60d866b2c0321b99ab66a9d9ea45ab
    note: the ROS 1 original that WAM-ROS2's CMakeLists lists; its own copy could not be read (confirm against the
      driver's file before a first run)
    fields:
      request:
        joints: sequence<float>
      response: {}
  wam_srvs/srv/LASERControl:
    driver: wam_ros2
    repository: UW-Advanced-Robotics-Lab/uwarl-barrett-ros-pkg
    path: wam_srvs/srv/LASERControl.srv
    commit: f53d5e9cce60d866b2c0321b99ab66a9d9ea45ab
    note: the ROS 1 original that WAM-ROS2's CMakeLists lists; its own copy could not be read (confirm against the
      driver's file before a first run)
    fields:
      request:
        turn_on: std_msgs/Bool
      response: {}
  wam_srvs/srv/LEDControl:
    driver: wam_ros2
    repository: UW-Advanced-Robotics-Lab/uwarl-barrett-ros-pkg
    path: wam_srvs/srv/LEDControl.srv
    commit: f53d5e9cce60d866b2c0321b99ab66a9d9ea45ab
    note: the ROS 1 original that WAM-ROS2's CMakeLists lists; its own copy could not be read (confirm against the
      driver's file before a first run)
    fields:
      request:
        turn_on: std_msgs/Bool
      response: {}
  wam_srvs/srv/OrtnMove:
    driver: wam_ros2
    repository: gaolongsen/WAM-ROS2
    path: wam_srvs/srv/OrtnMove.srv
    commit: 403efca9f83be3953bf076d251afd69ed4292412
    fields:
      request:
        orientation: float[4]
      response: {}
  wam_srvs/srv/PoseMove:
    driver: wam_ros2
    repository: UW-Advanced-Robotics-Lab/uwarl-barrett-ros-pkg
    path: wam_srvs/srv/PoseMove.srv
    commit: f53d5e9cce60d866b2c0321b99ab66a9d9ea45ab
    note: the ROS 1 original that WAM-ROS2's CMakeLists lists; its own copy could not be read (confirm against the
      driver's file before a first run)
    fields:
      request:
        pose: geometry_msgs/Pose
      response: {}
drivers:
  barrett_wam_node:
    repository: Task-Intelligent-Robotics-Research-Grp/aist_barrett (a copy of Barrett's barrett-ros2-pkg)
    commit: 0a4ef33c9b17c377f3fc73cd7d8548e66f1be51b
    paths: [wam_node/src/wam_publishers.h, wam_node/src/wam_subscribers.h, wam_node/src/wam_services.h]
    names_are_absolute: true
    joint_names: [q1, q2, q3, q4, q5, q6, q7]
    rate_hz: 500
    command_timeout_s: 0.5
    on_timeout: holds the measured joint positions
    first_command_is_executed: false
    publishes:
      /joint_states: sensor_msgs/msg/JointState
      /wam/ToolPose: geometry_msgs/msg/PoseStamped
      /wam/jointVelocity: sensor_msgs/msg/JointState
      /wam/toolVelocity: geometry_msgs/msg/TwistStamped
      /wam/trajectoryStatus: std_msgs/msg/Bool
    subscribes:
      /wam/RTJointPositionCMD: wam_msgs/msg/RTJointPositions
      /wam/RTJointVelocityCMD: wam_msgs/msg/RTJointVelocities
    services:
      /wam/moveToJointPosition: wam_msgs/srv/JointMove
      /wam/moveHome: std_srvs/srv/Trigger
      /wam/gravityCompensate: std_srvs/srv/SetBool
      /wam/holdJointPosition: std_srvs/srv/SetBool
      /wam/idle: std_srvs/srv/Trigger
      /wam/setVelocityLimit: wam_msgs/srv/VelocityLimit
  wam_ros2:
    repository: gaolongsen/WAM-ROS2
    commit: 403efca9f83be3953bf076d251afd69ed4292412
    paths: [wam_node/src/wam_node_ros2.cpp]
    names_are_absolute: false
    joint_names: [wam_j1, wam_j2, wam_j3, wam_j4, wam_j5, wam_j6, wam_j7]
    rate_hz: 500
    command_timeout_s: 0.3
    on_timeout: holds the measured joint positions
    first_command_is_executed: false
    publishes:
      wam/joint_states: sensor_msgs/msg/JointState
      wam/pose: geometry_msgs/msg/PoseStamped
      wam/move_is_done: std_msgs/msg/Bool
    subscribes:
      wam/jnt_pos_cmd: wam_msgs/msg/RTJointPos
      wam/jnt_vel_cmd: wam_msgs/msg/RTJointVel
    services:
      wam/joint_move: wam_srvs/srv/JointMove
      wam/go_home: std_srvs/srv/Empty
      wam/gravity_comp: wam_srvs/srv/GravityComp
      wam/hold_joint_pos: wam_srvs/srv/Hold
  geodude_ros2_control:
    repository: atharva620/geodude_ros2
    commit: 30aef5eef9cb3a2daecba0935ab4482612ce5718
    paths: [geodude_hardware/config/geodude_ros2_controllers.yaml, geodude_hardware/urdf/barrett.ros2_control.xacro]
    names_are_absolute: true
    joint_names:
      left: [left_j1, left_j2, left_j3, left_j4, left_j5, left_j6, left_j7]
      right: [right_j1, right_j2, right_j3, right_j4, right_j5, right_j6, right_j7]
    rate_hz: 500
    command_timeout_s: null  # none: the last setpoint is held
    controllers:
      left_arm_position_controller: joint_trajectory_controller/JointTrajectoryController
      right_arm_position_controller: joint_trajectory_controller/JointTrajectoryController
    free_drive: deactivate the arm's controller (the hardware idles the WAM, gravity compensated)
    publishes:
      /joint_states: sensor_msgs/msg/JointState
    subscribes:
      /left_arm_position_controller/joint_trajectory: trajectory_msgs/msg/JointTrajectory
      /right_arm_position_controller/joint_trajectory: trajectory_msgs/msg/JointTrajectory
    actions:
      /left_arm_position_controller/follow_joint_trajectory: control_msgs/action/FollowJointTrajectory
      /right_arm_position_controller/follow_joint_trajectory: control_msgs/action/FollowJointTrajectory
    services:
      /controller_manager/switch_controller: controller_manager_msgs/srv/SwitchController
      /controller_manager/list_controllers: controller_manager_msgs/srv/ListControllers

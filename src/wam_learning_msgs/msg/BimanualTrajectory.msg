# One rollout of the two-arm cell: a joint trajectory per arm.
# An arm whose trajectory has no points holds its current position.

trajectory_msgs/JointTrajectory left
trajectory_msgs/JointTrajectory right

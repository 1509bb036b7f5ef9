"""The graph for the real WAMs (drivers run robot-side).

`ros2 launch wam_bringup real_cell.launch.py [profile:=real_wam_node|real_ros2_control]`.
"""

from wam_bringup.launch_support import profile_launch_description


def generate_launch_description():
    return profile_launch_description('real_wam_node')

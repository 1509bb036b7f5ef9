"""The graph for the real WAMs (drivers run robot-side).

`ros2 launch wam_bringup real_cell.launch.py [profile:=barrett_wam_node|wam_ros2|geodude_ros2_control]`
(or ``real_ros2_control``, a generic ros2_control cell).
"""

from wam_bringup.launch_support import profile_launch_description


def generate_launch_description():
    return profile_launch_description('barrett_wam_node')

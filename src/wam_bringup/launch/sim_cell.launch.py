"""The simulated two-WAM cell: `ros2 launch wam_bringup sim_cell.launch.py [profile:=sim]`."""

from wam_bringup.launch_support import profile_launch_description


def generate_launch_description():
    return profile_launch_description('sim')

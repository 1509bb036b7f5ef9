# Source this file for a shell on the built workspace: the venv's Python and
# the ros_ws overlay (`source ros_ws/install/setup.bash` alone does the same,
# through the environment hook of wam_learning_msgs).
_wam_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck source=/dev/null
source "$_wam_root/ros_ws/install/setup.bash"
unset _wam_root

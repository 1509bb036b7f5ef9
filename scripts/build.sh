#!/usr/bin/env bash
# colcon build of ros_ws against the venv, which is the ament prefix (docs/design.md §2.1).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck source=/dev/null
source "$root/.venv/bin/activate"
export AMENT_PREFIX_PATH="$VIRTUAL_ENV" CMAKE_PREFIX_PATH="$VIRTUAL_ENV"
site_packages="$(python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
cd "$root/ros_ws"
colcon --log-level error build --symlink-install \
  --event-handlers console_cohesion- console_stderr- summary+ \
  --cmake-args -DWAM_VENV="$VIRTUAL_ENV" -DWAM_VENV_SITE_PACKAGES="$site_packages" -DBUILD_TESTING=OFF

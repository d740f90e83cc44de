#!/usr/bin/env bash
# System ROS 2 Jazzy, then the project's venv and ros2_ws overlay; then the command.
set -e
# shellcheck disable=SC1091
source /opt/ros/jazzy/setup.bash
# shellcheck disable=SC1091
source /rcm/scripts/env.sh
exec "$@"

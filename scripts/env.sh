# Source me from bash, from any directory: `source scripts/env.sh` (after `make setup`).
# Activates .venv and the ros2_ws overlay, so rclpy, rcm_msgs and the `rcm` command work.
# Safe under `set -u`: the venv and colcon scripts it sources are not, so -u is lifted meanwhile.

_rcm_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [[ ! -f $_rcm_root/.venv/bin/activate || ! -f $_rcm_root/ros2_ws/install/local_setup.bash ]]; then
  echo "[env] $_rcm_root is not set up: run 'make setup' first" >&2
  unset _rcm_root
  return 1
fi
case $- in *u*) _rcm_nounset=1 ;; *) _rcm_nounset=0 ;; esac
set +u

# shellcheck disable=SC1091
source "$_rcm_root/.venv/bin/activate"
# ROS from the PyPI wheels: the venv itself is the ROS prefix (with a sourced system ROS,
# AMENT_PREFIX_PATH and CMAKE_PREFIX_PATH already point at it).
if [[ -d $VIRTUAL_ENV/share/ament_index ]]; then
  for _rcm_var in AMENT_PREFIX_PATH CMAKE_PREFIX_PATH; do
    case ":${!_rcm_var}:" in
      *":$VIRTUAL_ENV:"*) ;;
      *) export "$_rcm_var=$VIRTUAL_ENV${!_rcm_var:+:${!_rcm_var}}" ;;
    esac
  done
fi
# colcon's overlay: our packages' PYTHONPATH, LD_LIBRARY_PATH (rcm_msgs) and prefixes.
# shellcheck disable=SC1091
source "$_rcm_root/ros2_ws/install/local_setup.bash"
# ament_python puts console scripts in lib/<pkg> (for `ros2 run`); put `rcm` on PATH too.
case ":$PATH:" in
  *":$_rcm_root/ros2_ws/install/rcm_planner/lib/rcm_planner:"*) ;;
  *) export PATH="$_rcm_root/ros2_ws/install/rcm_planner/lib/rcm_planner:$PATH" ;;
esac
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# Keep DDS discovery on this host unless the caller chose otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"

if ((_rcm_nounset)); then set -u; fi
unset _rcm_root _rcm_var _rcm_nounset

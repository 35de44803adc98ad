# Helpers for the scripts that run endoddc's ROS nodes outside rostest (sourced, not run): a
# private roscore on its own port, processes that are stopped when the script exits.
#   source scripts/ros_session.sh; ros_session_start BUILD_DIR; ...; (stopped on exit)

ros_session_pids=()

# Sources the build's devel space and starts a roscore on a free port of its own, so a user's
# running ROS system is neither disturbed nor used.
ros_session_start() {
  local build="$1"
  export PATH="/usr/bin:$PATH"
  # catkin's setup scripts read unset variables: not under `set -u`.
  local nounset=0
  [[ $- == *u* ]] && nounset=1
  set +u
  # shellcheck source=scripts/build_layout.sh
  source "$(dirname "${BASH_SOURCE[0]}")/build_layout.sh"
  endoddc_load_layout "$build" || return 1
  if [ -z "$ENDODDC_DEVEL_SPACE" ]; then
    echo "endoddc: $build was built without catkin (ENDODDC_BUILD_ROS=OFF): it has no ROS nodes" >&2
    return 1
  fi
  # shellcheck disable=SC1091
  source "$ENDODDC_DEVEL_SPACE/setup.bash"
  [ "$nounset" = 1 ] && set -u
  ros_session_start_sourced "${ROS_HOME:-$build/ros_home}"
}

# The same for an environment already sourced (an install space's setup.bash): a roscore on a free
# port, its log under ROS_HOME_DIR.
ros_session_start_sourced() {
  export ROS_HOME="$1"
  mkdir -p "$ROS_HOME"
  local port
  port="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
  export ROS_MASTER_URI="http://127.0.0.1:$port" ROS_IP=127.0.0.1
  roscore -p "$port" >"$ROS_HOME/roscore.log" 2>&1 &
  ros_session_pids+=($!)
  trap ros_session_stop EXIT
  local waited=0
  until rosparam list >/dev/null 2>&1; do
    sleep 0.5
    waited=$((waited + 1))
    if [ "$waited" -gt 60 ]; then
      echo "roscore did not come up (see $ROS_HOME/roscore.log)" >&2
      return 1
    fi
  done
}

# Runs a command in the background as part of the session; its pid is in $ros_session_last_pid.
ros_session_spawn() {
  "$@" &
  ros_session_last_pid=$!
  ros_session_pids+=("$ros_session_last_pid")
}

ros_session_stop() {
  local pid
  for ((i = ${#ros_session_pids[@]} - 1; i >= 0; i--)); do
    pid="${ros_session_pids[i]}"
    kill -INT "$pid" 2>/dev/null || true
  done
  for pid in "${ros_session_pids[@]}"; do
    for _ in $(seq 1 40); do kill -0 "$pid" 2>/dev/null || break; sleep 0.25; done
    kill -KILL "$pid" 2>/dev/null || true
  done
  ros_session_pids=()
}

#!/usr/bin/env bash
# The package as a robot team uses it: a fresh catkin workspace with endoddc in src/, catkin_make and
# catkin_make install; two torchrun ranks of the workspace's endoddc_train, launched as the README
# does; then, from the install space alone (a clean environment that sources only install/setup.bash):
#   - rospack finds endoddc and lists its nodelet plugin;
#   - a downstream package (test/workspace/endoddc_stats_listener), built in a second workspace on
#     top of the install space, find_package(catkin REQUIRED COMPONENTS endoddc)s and uses
#     endoddc/CompletionStats;
#   - roslaunch endoddc endoddc.launch loads the nodelet and publishes depth and stats for a few
#     frames of a synthetic bag written by the installed endoddc_synth_bag, as that package sees them.
#   scripts/check_workspace.sh [--pypi-torch VENV] [WORKSPACE_PARENT]
#     WORKSPACE_PARENT  holds catkin_ws/ and overlay_ws/ (default: a temporary folder, removed after
#                       a pass; a given one keeps catkin_ws/build and devel/ for the next run, the
#                       install space and the overlay are made anew). Not inside the checkout: its
#                       src/endoddc links back to the checkout, and roslaunch, which looks for a
#                       launch file through the whole package folder, would find every one again
#                       through the link
#     (default)         Debian's libtorch, tests off: the CPU robot's workspace
#     --pypi-torch VENV the GPU robot's workspace: PyPI's torch (scripts/pypi_torch.sh installs it
#                       into VENV), tests on, and every test run in the workspace's build before it
#                       is installed; CI's second leg (scripts/run_tests.sh), so the wheel's build
#                       is built once and both tested and installed
# catkin_make runs with --use-ninja, the generator of scripts/run_tests.sh's first leg.
# Exits non-zero on the first check that fails, with its log.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

if [ "${1:-}" = "--from-install" ]; then
  # Phase 2, in a clean environment: only the install space (and the overlay built on it).
  ws="$2"
  overlay="$3"
  set +u
  # shellcheck disable=SC1091
  source "$ws/install/setup.bash"
  set -u
  fail() { echo "check_workspace: FAIL: $*" >&2; exit 1; }
  case ":${CMAKE_PREFIX_PATH:-}:${ROS_PACKAGE_PATH:-}:" in
    *"$ws/devel"*|*"$ws/src"*) fail "the environment still names the devel space or the sources" ;;
  esac
  found="$(rospack find endoddc)"
  [ "$found" = "$ws/install/share/endoddc" ] || fail "rospack find endoddc: '$found', not the install space"
  echo "check_workspace: rospack find endoddc: $found"
  plugins="$(rospack plugins --attrib=plugin nodelet | grep '^endoddc ' || true)"
  [ "$plugins" = "endoddc $ws/install/share/endoddc/nodelet_plugins.xml" ] || fail "nodelet plugins: '$plugins'"
  echo "check_workspace: nodelet plugin: $plugins"

  echo "check_workspace: the downstream package, in a workspace on top of the install space"
  mkdir -p "$overlay/src"
  cp -r "$root/test/workspace/endoddc_stats_listener" "$overlay/src/"
  (cd "$overlay" && catkin_make -DCMAKE_BUILD_TYPE=Release >"$overlay/catkin_make.log" 2>&1) ||
    { tail -n 40 "$overlay/catkin_make.log"; fail "the downstream package did not build against the install space"; }
  set +u
  # shellcheck disable=SC1091
  source "$overlay/devel/setup.bash"
  set -u

  bag_dir="$ws/check"
  mkdir -p "$bag_dir"
  "$ws/install/lib/endoddc/endoddc_synth_bag" --out "$bag_dir/frames.bag" --frames 8 --seed 1001 --rate 10 --quiet ||
    fail "the installed endoddc_synth_bag did not run"
  # shellcheck source=scripts/ros_session.sh
  source "$root/scripts/ros_session.sh"
  ros_session_start_sourced "$ws/ros_home"
  ros_session_spawn roslaunch endoddc endoddc.launch >"$bag_dir/launch.log" 2>&1
  launch_pid=$ros_session_last_pid
  "$overlay/devel/lib/endoddc_stats_listener/stats_listener" 3 240 >"$bag_dir/listener.log" 2>&1 &
  listener_pid=$!
  # The bag in a loop until the listener has its frames: the nodelet subscribes once the listener
  # reaches it, and frames played before that are not seen.
  ros_session_spawn rosbag play --quiet --loop --rate 0.3 "$bag_dir/frames.bag" >"$bag_dir/play.log" 2>&1
  if wait "$listener_pid"; then status=0; else status=1; fi
  ros_session_stop
  cat "$bag_dir/listener.log"
  if [ "$status" -ne 0 ] || ! grep -q "frames of depth and stats" "$bag_dir/listener.log"; then
    tail -n 40 "$bag_dir/launch.log"
    fail "roslaunch endoddc endoddc.launch from the install space published no depth"
  fi
  kill -0 "$launch_pid" 2>/dev/null && fail "roslaunch did not stop"
  echo "check_workspace: the install space serves depth to a downstream package"
  exit 0
fi

pypi_torch=false
if [ "${1:-}" = "--pypi-torch" ]; then
  pypi_torch=true
  venv="${2:?check_workspace: --pypi-torch needs the folder of the venv to install torch into}"
  shift 2
fi
parent="${1:-}"
cleanup=false
if [ -z "$parent" ]; then
  parent="$(mktemp -d)"
  cleanup=true
fi
parent="$(realpath -m "$parent")"
case "$parent/" in
  "$(realpath "$root")/"*)
    echo "check_workspace: $parent is inside the checkout; give a folder outside it (see the usage)" >&2
    exit 2 ;;
esac
mkdir -p "$parent"
ws="$parent/catkin_ws"
overlay="$parent/overlay_ws"
# shellcheck source=scripts/build_jobs.sh
source "$root/scripts/build_jobs.sh"
jobs="$(endoddc_build_jobs)"
# shellcheck source=scripts/install_deps.sh
source "$root/scripts/install_deps.sh"
endoddc_install_deps
export PATH="/usr/bin:$PATH"
rm -rf "$ws/src" "$ws/install" "$overlay"
mkdir -p "$ws/src"
ln -s "$root" "$ws/src/endoddc"

cmake_args=(-DCMAKE_BUILD_TYPE=Release -DPYTHON_EXECUTABLE=/usr/bin/python3 -DPython3_EXECUTABLE=/usr/bin/python3)
if $pypi_torch; then
  # shellcheck source=scripts/pypi_torch.sh
  source "$root/scripts/pypi_torch.sh"
  torch_dir="$(endoddc_pypi_torch "$venv")"
  link_flags="$(endoddc_pypi_torch_link_flags)"
  cmake_args+=(-DCATKIN_ENABLE_TESTING=ON "-DTorch_DIR=$torch_dir/share/cmake/Torch"
               "-DCMAKE_EXE_LINKER_FLAGS=$link_flags" "-DCMAKE_SHARED_LINKER_FLAGS=$link_flags")
  what="PyPI's torch==$ENDODDC_TORCH_VERSION, tests on"
else
  cmake_args+=(-DCATKIN_ENABLE_TESTING=OFF)
  what="Debian's libtorch, tests off"
fi
# shellcheck disable=SC2206
cmake_args+=(${ENDODDC_CMAKE_ARGS:-})
started=$(date +%s)
echo "check_workspace: catkin_make in $ws ($what)"
(cd "$ws" && catkin_make --use-ninja "${cmake_args[@]}" -j"$jobs" >"$parent/catkin_make.log" 2>&1) ||
  { tail -n 60 "$parent/catkin_make.log"; echo "check_workspace: FAIL: catkin_make" >&2; exit 1; }
echo "check_workspace: built in $(( $(date +%s) - started )) s"
if $pypi_torch; then
  (cd "$ws" && catkin_make --use-ninja tests -j"$jobs" >"$parent/catkin_make_tests.log" 2>&1) ||
    { tail -n 60 "$parent/catkin_make_tests.log"; echo "check_workspace: FAIL: catkin_make tests" >&2; exit 1; }
  echo "check_workspace: tests built in $(( $(date +%s) - started )) s; every test, in the workspace's build"
  tests_started=$(date +%s)
  # Each test binary is one CTest entry; libtorch's thread pool is kept small on small machines.
  ROS_HOME="$ws/build/ros_home" OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}" \
    ctest --test-dir "$ws/build" --output-on-failure --timeout 1800 -j 1 ||
    { echo "check_workspace: FAIL: tests in the workspace's build ($what)" >&2; exit 1; }
  echo "check_workspace: tests passed in $(( $(date +%s) - tests_started )) s"
fi
echo "check_workspace: catkin_make install"
(cd "$ws" && catkin_make --use-ninja install -j"$jobs" >"$parent/catkin_make_install.log" 2>&1) ||
  { tail -n 60 "$parent/catkin_make_install.log"; echo "check_workspace: FAIL: catkin_make install" >&2; exit 1; }
# The README's torchrun launch in this layout: the trainer and the torchrun that the workspace
# build's endoddc_layout.sh names, two ranks, two steps of the tiny preset.
rm -rf "$parent/ddp" "$parent/torchrun"
(
  # shellcheck source=/dev/null
  source "$ws/build/endoddc_layout.sh"
  OMP_NUM_THREADS=1 "${ENDODDC_TORCHRUN:-torchrun}" --standalone --nproc_per_node=2 --redirects 2 --tee 1 \
    --log_dir "$parent/torchrun" --no_python "$ENDODDC_TOOLS_DIR/endoddc_train" \
    --config "$root/config/train/synthetic.yaml" --model tiny --frames 4 --val-frames 0 --batch-size 1 \
    --max-steps 2 --threads 1 --quiet --out "$parent/ddp"
) >"$parent/torchrun.log" 2>&1 && [ -f "$parent/ddp/model_last.safetensors" ] ||
  { tail -n 40 "$parent/torchrun.log"; echo "check_workspace: FAIL: two torchrun ranks of the workspace's endoddc_train" >&2; exit 1; }
echo "check_workspace: two torchrun ranks trained with the workspace's endoddc_train"
env -i HOME="$HOME" PATH="/usr/bin:/bin" LANG=C.UTF-8 bash "$root/scripts/check_workspace.sh" --from-install "$ws" "$overlay"
echo "check_workspace: passed in $(( $(date +%s) - started )) s"
if $cleanup; then rm -rf "$parent"; fi

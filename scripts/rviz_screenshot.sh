#!/usr/bin/env bash
# A screenshot of rviz/endoddc.rviz (the RGB, the dense depth and the coloured cloud) while a
# synthetic bag replays through the nodelet, taken headless under Xvfb.
#   scripts/rviz_screenshot.sh [OUT.png]     (default docs/rviz.png; needs a built tree)
# Installs rviz, Xvfb and ImageMagick (import) from Debian when they are missing.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${ENDODDC_BUILD_DIR:-$root/build}"
shot="${1:-$root/docs/rviz.png}"
# shellcheck source=scripts/build_layout.sh
source "$root/scripts/build_layout.sh"
endoddc_load_layout "$build"
bin="$ENDODDC_TOOLS_DIR"
[ -x "$bin/endoddc_synth_bag" ] || { echo "build first (scripts/run_tests.sh)" >&2; exit 1; }

missing=()
for pkg in rviz xvfb xauth imagemagick libgl1-mesa-dri; do
  [[ "$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null)" == *"install ok installed"* ]] || missing+=("$pkg")
done
if [ ${#missing[@]} -gt 0 ]; then
  sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

work="$build/rviz_screenshot"
rm -rf "$work"
mkdir -p "$work" "$(dirname "$shot")"
# 40 frames played at 1 frame/s: the node (about 5 frames/s here) completes every one.
"$bin/endoddc_synth_bag" --out "$work/scene.bag" --frames 40 --seed 1000 --rate 10 --quiet

# shellcheck source=scripts/ros_session.sh
source "$root/scripts/ros_session.sh"
ros_session_start "$build"
export LIBGL_ALWAYS_SOFTWARE=1  # Mesa's software renderer under Xvfb
ros_session_spawn xvfb-run -a -s "-screen 0 1400x900x24" bash -c "
  roslaunch endoddc replay.launch bag:='$work/scene.bag' rate:=0.1 rviz:=true >'$work/replay.log' 2>&1 &
  sleep 30
  import -window root '$shot'
  kill -INT %1; wait"
wait "$ros_session_last_pid" || true
[ -s "$shot" ] || { echo "no screenshot was taken (see $work/replay.log)" >&2; exit 1; }
echo "screenshot: $shot"

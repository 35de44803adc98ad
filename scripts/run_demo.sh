#!/usr/bin/env bash
# The main job on the embedded default: build endoddc and run the completion pipeline (what the
# nodelet runs) on a rendered synthetic frame with the CPU preset (config/model/small.yaml), printing
# per-stage latency. Until a trained model ships, the network has random weights: this times the
# pipeline, it does not complete depth usefully. The ROS demo (nodelet + rosbag replay + rviz) and
# the trained default model arrive with their issues.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${ENDODDC_BUILD_DIR:-$root/build}"

# shellcheck source=scripts/install_deps.sh
source "$root/scripts/install_deps.sh"
endoddc_install_deps
export PATH="/usr/bin:$PATH"

cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release ${ENDODDC_CMAKE_ARGS:-} >/dev/null
cmake --build "$build" -j "$(nproc)" --target endoddc_bench
bench="$(find "$build" -type f -name endoddc_bench -perm -u+x | head -n 1)"
"$bench" --model "$root/config/model/small.yaml" --height 256 --width 320 --iters 3 --warmup 1 --threads 2 "$@"

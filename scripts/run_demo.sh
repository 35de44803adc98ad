#!/usr/bin/env bash
# The main job on the embedded default: build endoddc and run the completion pipeline (what the
# nodelet runs) with the shipped model (models/endoddc_cpu.safetensors, linked into the library) on a
# rendered synthetic frame, printing per-stage latency. The ROS demo (bag replay through the nodelet,
# evaluated against ground truth) arrives with the bag-evaluation issue.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${ENDODDC_BUILD_DIR:-$root/build}"

# shellcheck source=scripts/install_deps.sh
source "$root/scripts/install_deps.sh"
endoddc_install_deps
export PATH="/usr/bin:$PATH"

cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DPYTHON_EXECUTABLE=/usr/bin/python3 \
  -DPython3_EXECUTABLE=/usr/bin/python3 ${ENDODDC_CMAKE_ARGS:-} >/dev/null
cmake --build "$build" -j "$(nproc)" --target endoddc_bench
bench="$(find "$build" -type f -name endoddc_bench -perm -u+x | head -n 1)"
"$bench" --height 256 --width 320 --iters 5 --warmup 1 --threads 2 "$@"

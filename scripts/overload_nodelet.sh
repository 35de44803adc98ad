#!/usr/bin/env bash
# Overload check of the depth-completion node: endoddc_node (the shipped model on the CPU) under
# frames published at twice the rate it sustains, for 5 minutes; reports end-to-end latency
# percentiles (first and last window), the node's drops and its resident memory over the run.
#   scripts/overload_nodelet.sh [--rate-factor F]        (needs a built tree: scripts/run_tests.sh)
# ENDODDC_OVERLOAD_S sets the duration (default 300 s).
# The report goes to $build/overload/report.json and stdout.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${ENDODDC_BUILD_DIR:-$root/build}"
# shellcheck source=scripts/ros_session.sh
source "$root/scripts/ros_session.sh"

# shellcheck source=scripts/build_layout.sh
source "$root/scripts/build_layout.sh"
endoddc_load_layout "$build"
bin="$ENDODDC_TOOLS_DIR"
if [ ! -x "$bin/endoddc_node" ] || [ ! -x "$bin/endoddc_load_test" ]; then
  echo "build first (scripts/run_tests.sh): $bin/endoddc_node is missing" >&2
  exit 1
fi
out="$build/overload"
mkdir -p "$out"
ros_session_start "$build"
ros_session_spawn "$bin/endoddc_node" _config_file:="$root/config/endoddc.yaml" \
  >"$out/node.log" 2>&1
node_pid=$ros_session_last_pid
"$bin/endoddc_load_test" --duration "${ENDODDC_OVERLOAD_S:-300}" --pid "$node_pid" --out "$out/report.json" "$@"
if ! kill -0 "$node_pid" 2>/dev/null; then
  echo "the node died during the run (see $out/node.log)" >&2
  exit 1
fi
echo "report: $out/report.json; node log: $out/node.log"

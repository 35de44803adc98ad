#!/usr/bin/env bash
# launch_arguments.sh LAUNCH_DIR
# launch/endoddc.launch sets a nodelet parameter from an argument only when the argument is given
# (an empty one keeps the configuration file's value), puts everything in the `camera` namespace,
# and passes both transports and the manager's threads. roslaunch --dump-params needs no master.
set -euo pipefail
launch="$1/endoddc.launch"
failed=0
fail() { echo "FAIL: $*"; failed=1; }
params() { roslaunch --dump-params "$launch" "$@"; }

defaults="$(params)"
for key in weights device allow_cpu_fallback sparse_input; do
  if grep -q "^/endoddc/$key:" <<< "$defaults"; then fail "without arguments, ~$key is set and overrides the YAML"; fi
done
grep -q "^/endoddc/config_file: .*config/endoddc.yaml$" <<< "$defaults" || fail "the default configuration file is not passed"
grep -qx "/endoddc/image_transport: raw" <<< "$defaults" || fail "~image_transport is not raw by default"
grep -qx "/endoddc/depth_image_transport: raw" <<< "$defaults" || fail "~depth_image_transport is not raw by default"

given="$(params camera:=endoscope weights:=package://endoddc/models/endoddc_cpu.safetensors device:=cuda:1 \
  allow_cpu_fallback:=false sparse_input:=points image_transport:=compressed depth_image_transport:=compressedDepth \
  num_worker_threads:=2)"
for expected in "/endoscope/endoddc/weights: package://endoddc/models/endoddc_cpu.safetensors" \
    "/endoscope/endoddc/device: cuda:1" "/endoscope/endoddc/allow_cpu_fallback: false" \
    "/endoscope/endoddc/sparse_input: points" "/endoscope/endoddc/image_transport: compressed" \
    "/endoscope/endoddc/depth_image_transport: compressedDepth" "/endoscope/endoddc_manager/num_worker_threads: 2"; do
  grep -qxF "$expected" <<< "$given" || fail "expected '$expected' in:"$'\n'"$given"
done
nodes="$(roslaunch --nodes "$launch" camera:=endoscope)"
[ "$(echo "$nodes" | sort | tr '\n' ' ')" = "/endoscope/endoddc /endoscope/endoddc_manager " ] || fail "nodes in the camera namespace: $nodes"
exit "$failed"

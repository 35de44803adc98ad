#!/usr/bin/env bash
# The README's bag table: endoddc_evaluate_bag with the shipped model on synthetic bags of unseen
# scenes (endoddc_synth_bag, seed 1000: 60 frames at 256x320, 500 points, the sparse depth as a
# registered image and, for the default scene, also as the ToF cloud moved with /tf_static).
#   scripts/evaluate_synthetic_bags.sh [OUT]        (after a build)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck source=scripts/build_layout.sh
source "$root/scripts/build_layout.sh"
if [ -z "${ENDODDC_BIN_DIR:-}" ]; then endoddc_load_layout "${ENDODDC_BUILD_DIR:-$root/build}"; fi
bin="${ENDODDC_BIN_DIR:-$ENDODDC_TOOLS_DIR}"
out="${1:-${TMPDIR:-/tmp}/endoddc_bag_eval}"
mkdir -p "$out"
for settings in default randomized all; do
  [ -f "$out/$settings.bag" ] || "$bin/endoddc_synth_bag" --out "$out/$settings.bag" --frames 60 --seed 1000 \
    --settings "$settings" --quiet
  "$bin/endoddc_evaluate_bag" --bag "$out/$settings.bag" --out "$out/eval_$settings" --threads 2 --quiet \
    >"$out/eval_$settings.txt"
  echo "evaluated: $settings"
done
"$bin/endoddc_evaluate_bag" --bag "$out/default.bag" --sparse-topic /sparse_points --out "$out/eval_default_cloud" \
  --threads 2 --quiet >"$out/eval_default_cloud.txt"

/usr/bin/python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
print("| bag (60 frames) | model RMSE / MAE mm | nearest RMSE / MAE mm | IP-Basic RMSE / MAE mm | model latency ms (median / p90) |")
print("|---|---:|---:|---:|---:|")
for name, label in [("default", "default scene, sparse image"), ("default_cloud", "default scene, ToF cloud via /tf_static"),
                    ("randomized", "randomized settings"), ("all", "all four held-out settings")]:
    j = json.load(open(f"{out}/eval_{name}/summary.json"))
    n, i = j["baselines"]["nearest"], j["baselines"]["ip_basic"]
    print(f"| {label} | {j['rmse_mm']:.2f} / {j['mae_mm']:.2f} | {n['rmse_mm']:.2f} / {n['mae_mm']:.2f} | "
          f"{i['rmse_mm']:.2f} / {i['mae_mm']:.2f} | {j['latency_ms']['median']:.0f} / {j['latency_ms']['p90']:.0f} |")
PY

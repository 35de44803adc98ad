#!/usr/bin/env bash
# The README's few-step table: the shipped model on the synthetic test split (scene seed 1000,
# never used in training; 500 points) with the diffusion's DDIM schedule varied at inference —
# 20, 10, 5, 2 and 1 steps with the reference's leading spacing and with trailing spacing, and a
# start from the coarse depth at t = 499 and t = 199 — RMSE, MAE and the pipeline's latency.
#   scripts/evaluate_sampling_schedules.sh [OUT]    (after a build; FRAMES=50 test frames)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck source=scripts/build_layout.sh
source "$root/scripts/build_layout.sh"
if [ -z "${ENDODDC_BIN_DIR:-}" ]; then endoddc_load_layout "${ENDODDC_BUILD_DIR:-$root/build}"; fi
bin="${ENDODDC_BIN_DIR:-$ENDODDC_TOOLS_DIR}"
out="${1:-${TMPDIR:-/tmp}/endoddc_sampling_eval}"
frames="${FRAMES:-50}"
mkdir -p "$out"
data="$out/data_default"
[ -f "$data/manifest.json" ] || "$bin/endoddc_synth" --out "$data" --frames $((2 * frames)) --seed 1000 \
  --split 0.5 0 0.5 --quiet

run() {  # name, then endoddc_evaluate's sampling flags
  local name="$1"
  shift
  "$bin/endoddc_evaluate" --data "$data" --format c3vd --out "$out/$name" --points 500 --threads 2 --panels 0 \
    --baselines nearest --quiet "$@" >"$out/$name.txt"
  echo "evaluated: $name"
}
run model --sampling model
for steps in 20 10 5 2 1; do
  run "leading_$steps" --sampling-steps "$steps" --timestep-spacing leading --start-step 0
  run "trailing_$steps" --sampling-steps "$steps" --timestep-spacing trailing --start-step 0
done
for start in 499 199; do
  for steps in 5 2 1; do
    run "trailing_${steps}_from_$start" --sampling-steps "$steps" --timestep-spacing trailing --start-step "$start"
  done
done

/usr/bin/python3 - "$out" <<'PY'
import json, os, sys
out = sys.argv[1]
rows = ["model"] + [f"{s}_{n}" for n in (20, 10, 5, 2, 1) for s in ("leading", "trailing")] + \
       [f"trailing_{n}_from_{t}" for t in (499, 199) for n in (5, 2, 1)]
print("| schedule | RMSE mm | MAE mm | diffusion ms (median) | total ms (median / p90) |")
print("|---|---:|---:|---:|---:|")
for r in rows:
    j = json.load(open(os.path.join(out, r, "summary.json")))
    lat = j["latency_ms"]
    print(f"| {j['sampling']} | {j['rmse_mm']:.3f} | {j['mae_mm']:.3f} | "
          f"{j['stage_latency_median_ms']['diffusion']:.1f} | {lat['median']:.0f} / {lat['p90']:.0f} |")
b = json.load(open(os.path.join(out, "model", "summary.json")))["baselines"]["nearest"]
print(f"| nearest fill (baseline) | {b['rmse_mm']:.3f} | {b['mae_mm']:.3f} | | |")
PY

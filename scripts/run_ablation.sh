#!/usr/bin/env bash
# The README's ablation of the sensor design (README "Sensors and densities"): one row per design,
# each trained with the same budget from the same start (the 2-step model the sensor stage began
# from) on the same kind of data, and judged on the same test scenes with the same samples.
#   scripts/run_ablation.sh OUT [STEPS]     (after a build; STEPS = 750 optimizer steps of 2 images)
# Rows: the start model as it is; 500 uniform points; the sensor range; the sensor range without
# photometric randomization (the renderer's defaults); each with and without the pipeline's sample
# correction. Test scenes: SETTINGS (default "randomized all"), all four patterns at 50 / 500 / 5000 /
# 50000 points, FRAMES (20) frames each. Training runs one thread each, two at a time.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${ENDODDC_BIN_DIR:-$root/build/devel/lib/endoddc}"
out="${1:?usage: scripts/run_ablation.sh OUT [STEPS]}"
steps="${2:-750}"
start="${START_WEIGHTS:-$out/start.safetensors}"
export FRAMES="${FRAMES:-20}" SETTINGS="${SETTINGS:-randomized all}"
mkdir -p "$out"
# The start: the 2-step model as committed before the sensor stage replaced it.
[ -f "$start" ] || git -C "$root" show "${START_COMMIT:-b0eb7ef}:models/endoddc_cpu.safetensors" > "$start"

config_for() {  # NAME SENSOR_RANGE RANDOMIZE -> a config of the sensor stage with that design
  sed -e "s|^  sensor_range: .*|  sensor_range: $2|" -e "s|^  randomize: .*|  randomize: $3|" \
    -e "s|^init_weights: .*|init_weights: $start|" -e "s|^  milestones: .*|  milestones: []|" \
    "$root/config/train/shipped_sensors.yaml" > "$out/$1.yaml"
}
train_row() {  # NAME SENSOR_RANGE RANDOMIZE
  config_for "$1" "$2" "$3"
  [ -f "$out/$1/model_last.safetensors" ] || "$bin/endoddc_train" --config "$out/$1.yaml" --out "$out/$1" \
    --max-steps "$steps" --epochs 1 --threads 1 --quiet --resume > "$out/$1.log" 2>&1
}
train_row uniform500 false true &
train_row range true true &
wait
train_row range_no_photometric true false

evaluate_row() {  # NAME WEIGHTS
  WEIGHTS="$2" THREADS=2 "$root/scripts/evaluate_sensors.sh" "$out/eval_$1" > "$out/eval_$1.md"
  WEIGHTS="$2" THREADS=2 "$root/scripts/evaluate_sensors.sh" "$out/eval_$1_raw" --no-sample-correction \
    > "$out/eval_$1_raw.md"
}
evaluate_row start "$start"
for row in uniform500 range range_no_photometric; do evaluate_row "$row" "$out/$row/model_last.safetensors"; done

/usr/bin/python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
rows = [("start (500 uniform, 49 min)", "start"), ("+ 500 uniform", "uniform500"), ("+ sensor range", "range"),
        ("+ sensor range, no photometric randomization", "range_no_photometric")]
def mean_gain(d, key, pattern=None):
    v = [r[key] for k, r in d.items() if pattern is None or k.split("/")[1] == pattern]
    return 100 * sum(v) / len(v)
print("| design | sample correction | mean RMSE gain | uniform 50 / 500 / 5000 / 50000 (RMSE gain, all held out) | grid / spots / stereo (mean RMSE gain) | losses |")
print("|---|---|---:|---:|---:|---:|")
for label, name in rows:
    for suffix, corr in (("_raw", "off"), ("", "on")):
        d = json.load(open(f"{out}/eval_{name}{suffix}/digest.json"))
        uni = " / ".join(f"{100 * d[f'all/uniform/{n}']['gain_rmse']:+.0f}" for n in (50, 500, 5000, 50000))
        pats = " / ".join(f"{mean_gain(d, 'gain_rmse', p):+.0f}" for p in ("grid", "spots", "stereo"))
        losses = sum(1 for r in d.values() if r["gain_rmse"] <= 0 or r["gain_mae"] <= 0)
        print(f"| {label} | {corr} | {mean_gain(d, 'gain_rmse'):+.0f} % | {uni} | {pats} | {losses} of {len(d)} |")
PY

#!/usr/bin/env bash
# The README's ablation of the sensor design (README "Sensors and densities"): one row per design,
# each trained with the same budget from the same start (the 2-step model the sensor stage began
# from) on the same kind of data, and judged on the same test scenes with the same samples.
#   scripts/run_ablation.sh OUT [STEPS]     (after a build; STEPS = 750 optimizer steps of 2 images)
# Rows: the start model as it is; 500 uniform points; the sensor range; the sensor range without
# photometric randomization (the renderer's defaults); the sensor range with the network's
# classical pre-fill (ModelOptions::prefill: nearest fill or IP-Basic fed to the depth stem); each
# with and without the pipeline's sample correction (the photometric row with it only). A row
# whose model and evaluation are in OUT already is kept. Test scenes: SETTINGS (default "all", every held-out
# setting together), all four patterns at 50 / 500 / 5000 / 50000 points, FRAMES (20) frames each.
# Training runs one thread each, two at a time.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck source=scripts/build_layout.sh
source "$root/scripts/build_layout.sh"
if [ -z "${ENDODDC_BIN_DIR:-}" ]; then endoddc_load_layout "${ENDODDC_BUILD_DIR:-$root/build}"; fi
bin="${ENDODDC_BIN_DIR:-$ENDODDC_TOOLS_DIR}"
out="${1:?usage: scripts/run_ablation.sh OUT [STEPS]}"
steps="${2:-750}"
start="${START_WEIGHTS:-$out/start.safetensors}"
export FRAMES="${FRAMES:-20}" SETTINGS="${SETTINGS:-all}" THREADS="${THREADS:-2}"
mkdir -p "$out"
# The start: the 2-step model as committed before the sensor stage replaced it.
[ -f "$start" ] || git -C "$root" show "${START_COMMIT:-b0eb7ef}:models/endoddc_cpu.safetensors" > "$start"

config_for() {  # NAME SENSOR_RANGE RANDOMIZE PREFILL -> a config of the sensor stage with that design
  local model="$root/config/model/cpu_fast.yaml"
  if [ "$4" != none ]; then
    model="$out/$1_model.yaml"
    { cat "$root/config/model/cpu_fast.yaml"; echo "prefill: $4"; } > "$model"
  fi
  sed -e "s|^  sensor_range: .*|  sensor_range: $2|" -e "s|^  randomize: .*|  randomize: $3|" \
    -e "s|^init_weights: .*|init_weights: $start|" -e "s|^  milestones: .*|  milestones: []|" \
    -e "s|^model: .*|model: $model|" "$root/config/train/shipped_sensors.yaml" > "$out/$1.yaml"
}
train_row() {  # NAME SENSOR_RANGE RANDOMIZE [PREFILL]
  config_for "$1" "$2" "$3" "${4:-none}"
  [ -f "$out/$1/model_last.safetensors" ] || "$bin/endoddc_train" --config "$out/$1.yaml" --out "$out/$1" \
    --max-steps "$steps" --epochs 1 --threads 1 --quiet --resume > "$out/$1.log" 2>&1
}
train_row uniform500 false true &
train_row range true true &
wait
train_row range_no_photometric true false
train_row range_prefill_nearest true true nearest &
train_row range_prefill_ip_basic true true ip_basic &
wait

evaluate() {  # NAME WEIGHTS [endoddc_evaluate flags]
  [ -f "$out/final_$1/digest.json" ] && return
  WEIGHTS="$2" "$root/scripts/evaluate_sensors.sh" "$out/final_$1" "${@:3}" > "$out/final_$1.md"
}
evaluate start_raw "$start" --no-sample-correction
evaluate start "$start"
for row in uniform500 range range_prefill_nearest range_prefill_ip_basic; do
  evaluate "${row}_raw" "$out/$row/model_last.safetensors" --no-sample-correction
  evaluate "$row" "$out/$row/model_last.safetensors"
done
evaluate range_no_photometric "$out/range_no_photometric/model_last.safetensors"

/usr/bin/python3 - "$out" "${SETTINGS%% *}" <<'PY'
import json, sys
out, setting = sys.argv[1], sys.argv[2]
rows = [("the start model (500 uniform points)", "start"), ("+ 500 uniform points", "uniform500"),
        ("+ the sensor range", "range"), ("+ the sensor range, no photometric randomization", "range_no_photometric"),
        ("+ the sensor range, nearest pre-fill fed to the network", "range_prefill_nearest"),
        ("+ the sensor range, IP-Basic pre-fill fed to the network", "range_prefill_ip_basic")]
print("| design | sample correction | uniform 50 / 500 / 5000 / 50000 | grid | spots | stereo | wins (RMSE and MAE) |")
print("|---|---|---:|---:|---:|---:|---:|")
for label, name in rows:
    for suffix, corr in (("_raw", "off"), ("", "on")):
        try:
            d = json.load(open(f"{out}/final_{name}{suffix}/digest.json"))
        except FileNotFoundError:
            continue
        cell = lambda p, n: f"{100 * d[f'{setting}/{p}/{n}']['gain_rmse']:+.0f}"
        uni = " / ".join(cell("uniform", n) for n in (50, 500, 5000, 50000))
        pats = [" / ".join(cell(p, n) for n in (50, 500, 5000, 50000)) for p in ("grid", "spots", "stereo")]
        wins = sum(1 for r in d.values() if r["gain_rmse"] > 0 and r["gain_mae"] > 0)
        print(f"| {label} | {corr} | {uni} | " + " | ".join(pats) + f" | {wins} of {len(d)} |")
PY

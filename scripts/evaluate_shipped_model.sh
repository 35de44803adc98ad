#!/usr/bin/env bash
# The README's tables for the shipped model: endoddc_evaluate on synthetic test splits whose scene
# seeds were never used in training (seed 1000; training uses 43), at the renderer's defaults, at
# settings drawn from the training ranges, and at each held-out setting outside them
# (data/scene_randomization.h), 500 points; the default split also with the sparsity sweep.
#   scripts/evaluate_shipped_model.sh [OUT]        (after a build; FRAMES=50 test frames per split)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${ENDODDC_BIN_DIR:-$root/build/devel/lib/endoddc}"
out="${1:-${TMPDIR:-/tmp}/endoddc_shipped_eval}"
frames="${FRAMES:-50}"
weights="${WEIGHTS:-}"  # empty: the shipped model

mkdir -p "$out"
for settings in default randomized light_placement exposure_mode tissue wall_shape all; do
  data="$out/data_$settings"
  [ -f "$data/manifest.json" ] || "$bin/endoddc_synth" --out "$data" --frames $((2 * frames)) --seed 1000 \
    --split 0.5 0 0.5 --settings "$settings" --quiet
  extra=()
  [ "$settings" = default ] && extra=(--sweep 50,500,5000,50000)
  [ -n "$weights" ] && extra+=(--weights "$weights")
  "$bin/endoddc_evaluate" --data "$data" --format c3vd --out "$out/eval_$settings" --points 500 --threads 2 \
    --quiet "${extra[@]}" > "$out/eval_$settings.txt"
  echo "evaluated: $settings"
done
# The online self-check (10 % of the points held out) on a familiar and an unfamiliar family: how well
# its estimate orders the frames by their true error.
for settings in default all; do
  "$bin/endoddc_evaluate" --data "$out/data_$settings" --format c3vd --out "$out/selfcheck_$settings" --points 500 \
    --threads 2 --self-check --panels 0 --quiet ${weights:+--weights "$weights"} > "$out/selfcheck_$settings.txt"
done

/usr/bin/python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
def load(s): return json.load(open(f"{out}/eval_{s}/summary.json"))
print("\n| test scenes | model RMSE / MAE mm | nearest RMSE / MAE mm | IP-Basic RMSE / MAE mm | model vs better baseline (RMSE, MAE) |")
print("|---|---:|---:|---:|---:|")
for s in ["default", "randomized", "light_placement", "exposure_mode", "tissue", "wall_shape", "all"]:
    j = load(s); b = j["baselines"]
    best_rmse = min(b["nearest"]["rmse_mm"], b["ip_basic"]["rmse_mm"])
    best_mae = min(b["nearest"]["mae_mm"], b["ip_basic"]["mae_mm"])
    print(f"| {s} | {j['rmse_mm']:.2f} / {j['mae_mm']:.2f} | {b['nearest']['rmse_mm']:.2f} / {b['nearest']['mae_mm']:.2f} "
          f"| {b['ip_basic']['rmse_mm']:.2f} / {b['ip_basic']['mae_mm']:.2f} "
          f"| {100 * (1 - j['rmse_mm'] / best_rmse):+.0f} %, {100 * (1 - j['mae_mm'] / best_mae):+.0f} % better |")
j = load("default")
print("\n| points | model RMSE / REL | nearest RMSE / REL | IP-Basic RMSE / REL |")
print("|---:|---:|---:|---:|")
for n, p in sorted(j["sweep"].items(), key=lambda kv: int(kv[0])):
    b = p["baselines"]
    print(f"| {n} | {p['rmse_mm']:.2f} / {p['rel']:.3f} | {b['nearest']['rmse_mm']:.2f} / {b['nearest']['rel']:.3f} "
          f"| {b['ip_basic']['rmse_mm']:.2f} / {b['ip_basic']['rel']:.3f} |")
for s in ["default", "all"]:
    c = json.load(open(f"{out}/selfcheck_{s}/summary.json"))["self_check"]
    print(f"self-check on {s}: {c['checked_frames']} frames, model worse on {c['model_worse_frames']} "
          f"(truly {c['truly_worse_frames']}), verdict agreement {c['verdict_agreement']:.2f}, "
          f"rank correlation of estimated and true MAE {c['mae_rank_correlation']:.2f}")
print(f"\nlatency (default, 500 points): median {j['latency_ms']['median']:.0f} ms, p90 {j['latency_ms']['p90']:.0f} ms")
PY

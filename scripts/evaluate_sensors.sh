#!/usr/bin/env bash
# The shipped model (or WEIGHTS) across densities, sensor patterns and scene settings: the README's
# "Sensors and densities" tables and the ablation's figures. For every setting and pattern,
# endoddc_evaluate on a synthetic test split whose scene seeds were never used in training (seed
# 1000; training uses 43..66) with the sweep over COUNTS; every method gets the same samples. Each
# test frame is a scene of its own (SCENE_FRAMES=1): a split of one scene measures that scene, and
# on a held-out setting two scenes differ by more than two models do.
#   scripts/evaluate_sensors.sh OUT [extra endoddc_evaluate flags, e.g. --no-sample-correction]
# Environment: FRAMES (test frames per split, 50), SCENE_FRAMES (test frames per scene, 1),
# SCENE_SEED (1000; the tuning split is 2000), SETTINGS, PATTERNS, COUNTS (comma-separated),
# WEIGHTS (a safetensors file; empty = the shipped model), ENDODDC_EVAL_DATA (where the splits are
# kept between runs), REUSE=1 (keep the runs already in OUT). Writes OUT/digest.json and prints the
# tables.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck source=scripts/build_layout.sh
source "$root/scripts/build_layout.sh"
if [ -z "${ENDODDC_BIN_DIR:-}" ]; then endoddc_load_layout "${ENDODDC_BUILD_DIR:-$root/build}"; fi
bin="${ENDODDC_BIN_DIR:-$ENDODDC_TOOLS_DIR}"
out="${1:?usage: scripts/evaluate_sensors.sh OUT [endoddc_evaluate flags]}"
shift
frames="${FRAMES:-50}"
scene_frames="${SCENE_FRAMES:-1}"
scene_seed="${SCENE_SEED:-1000}"
settings_list="${SETTINGS:-default randomized light_placement exposure_mode tissue wall_shape all}"
patterns="${PATTERNS:-uniform grid spots stereo}"
counts="${COUNTS:-50,500,5000,50000}"
weights="${WEIGHTS:-}"
data_root="${ENDODDC_EVAL_DATA:-${TMPDIR:-/tmp}/endoddc_eval_data}"
first_count="${counts%%,*}"

mkdir -p "$out" "$data_root"
for settings in $settings_list; do
  data="$data_root/${settings}_${frames}_seed${scene_seed}_scenes_of_$scene_frames"
  [ -f "$data/manifest.json" ] || "$bin/endoddc_synth" --out "$data" --frames $((2 * frames)) --seed "$scene_seed" \
    --split 0.5 0 0.5 --frames-per-sequence "$scene_frames" --settings "$settings" --quiet
  for pattern in $patterns; do
    # REUSE=1 keeps runs that finished before (their summary.json is there).
    [ -n "${REUSE:-}" ] && [ -f "$out/eval_${settings}_$pattern/summary.json" ] && continue
    "$bin/endoddc_evaluate" --data "$data" --format c3vd --out "$out/eval_${settings}_$pattern" --threads "${THREADS:-2}" \
      --points "$first_count" --sweep "$counts" --pattern "$pattern" --panels 0 --quiet \
      ${weights:+--weights "$weights"} "$@" > "$out/eval_${settings}_$pattern.txt"
  done
  echo "evaluated: $settings" >&2
done

/usr/bin/python3 - "$out" "$settings_list" "$patterns" <<'PY'
import json, sys
out, settings, patterns = sys.argv[1], sys.argv[2].split(), sys.argv[3].split()
digest, losses = {}, []
for s in settings:
    for p in patterns:
        sweep = json.load(open(f"{out}/eval_{s}_{p}/summary.json"))["sweep"]
        for n, r in sorted(sweep.items(), key=lambda kv: int(kv[0])):
            b = r["baselines"]
            best = {k: min(v[k] for v in b.values()) for k in ("rmse_mm", "mae_mm")}
            row = {"model_rmse": r["rmse_mm"], "model_mae": r["mae_mm"], "best_rmse": best["rmse_mm"],
                   "best_mae": best["mae_mm"], "points": r["sparse_count"],
                   "gain_rmse": 1 - r["rmse_mm"] / best["rmse_mm"], "gain_mae": 1 - r["mae_mm"] / best["mae_mm"]}
            if r.get("self_check"):
                c = r["self_check"]
                row["self_check"] = {k: c[k] for k in ("checked_frames", "model_worse_frames", "truly_worse_frames",
                                                       "verdict_agreement", "mae_rank_correlation")}
            digest[f"{s}/{p}/{n}"] = row
            if row["gain_rmse"] <= 0 or row["gain_mae"] <= 0: losses.append(f"{s}/{p}/{n}")
json.dump(digest, open(f"{out}/digest.json", "w"), indent=1)
for p in patterns:
    counts = sorted({int(k.split("/")[2]) for k in digest if k.split("/")[1] == p})
    print(f"\n{p}: model RMSE / MAE mm (gain over the better baseline in RMSE, MAE)")
    print("| test scenes | " + " | ".join(f"{n} points" for n in counts) + " |")
    print("|---|" + "---:|" * len(counts))
    for s in settings:
        cells = []
        for n in counts:
            r = digest[f"{s}/{p}/{n}"]
            cells.append(f"{r['model_rmse']:.2f} / {r['model_mae']:.2f} ({100 * r['gain_rmse']:+.0f} %, {100 * r['gain_mae']:+.0f} %)")
        print(f"| {s} | " + " | ".join(cells) + " |")
checks = {k: r["self_check"] for k, r in digest.items() if "self_check" in r}
if checks:
    print("\n| test scenes / pattern / points | frames checked | model flagged worse | truly worse | verdict agreement | rank correlation |")
    print("|---|---:|---:|---:|---:|---:|")
    for k, c in checks.items():
        print(f"| {k} | {c['checked_frames']} | {c['model_worse_frames']} | {c['truly_worse_frames']} "
              f"| {c['verdict_agreement']:.2f} | {c['mae_rank_correlation']:.2f} |")
print(f"\nlosses to the better baseline (RMSE or MAE): {len(losses)} of {len(digest)}" + (": " + ", ".join(losses) if losses else ""))
PY

#!/usr/bin/env bash
# Training images per second on this machine for a model (default: the shipped model's network of
# stages 4 to 12, the nearest pre-fill), one process and two ranks (torchrun: the one of the
# build's libtorch), from train_log.csv (the mean over the steps after the first two, which pay
# for allocation). The shipped run's config with this model at the model's own input size (the
# shipped 128x160; the presets 256x320), batch 2 per rank, no validation.
#   scripts/measure_training_throughput.sh [MODEL_YAML_OR_PRESET] [STEPS]
# Environment: ENDODDC_TRAIN_DEVICE (cpu; cuda: each rank on its own GPU), ENDODDC_TRAIN_PRECISION
# (fp32 | bf16), ENDODDC_TRAIN_RANKS (the launches, "1 2"; "1" on a machine with one GPU),
# ENDODDC_BUILD_DIR or ENDODDC_BIN_DIR (where endoddc_train is).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck source=scripts/build_layout.sh
source "$root/scripts/build_layout.sh"
requested_torchrun="${ENDODDC_TORCHRUN:-}"  # the caller's choice wins over the build's
if [ -z "${ENDODDC_BIN_DIR:-}" ]; then endoddc_load_layout "${ENDODDC_BUILD_DIR:-$root/build}"; fi
bin="${ENDODDC_BIN_DIR:-$ENDODDC_TOOLS_DIR}"
torchrun="${requested_torchrun:-${ENDODDC_TORCHRUN:-torchrun}}"
model="${1:-$root/config/model/cpu_prefill.yaml}"
label="${model#"$root"/}"
steps="${2:-12}"
[ "$steps" -ge 3 ] 2>/dev/null || { echo "STEPS must be a number >= 3 (the first two are not counted)" >&2; exit 2; }
device="${ENDODDC_TRAIN_DEVICE:-cpu}"
precision="${ENDODDC_TRAIN_PRECISION:-fp32}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
height=256 width=320
case "$model" in *cpu*.yaml) height=128 width=160 ;; esac
sed -e "s|^model: .*|model: $model|" -e "s|^  height: .*|  height: $height|" -e "s|^  width: .*|  width: $width|" \
  -e "s|^  val_frames: .*|  val_frames: 0|" "$root/config/train/shipped.yaml" > "$work/config.yaml"
train=("$bin/endoddc_train" --config "$work/config.yaml" --max-steps "$steps" --device "$device"
       --precision "$precision" --quiet)

mean_rate() {  # images/s over steps 3.. of a train_log.csv
  "${PYTHON:-python3}" -c "import csv,sys; r=[float(x['images_per_s']) for x in csv.DictReader(open(sys.argv[1]))][2:]; print(f'{sum(r)/len(r):.3f}')" "$1"
}
for ranks in ${ENDODDC_TRAIN_RANKS:-1 2}; do
  if [ "$ranks" = 1 ]; then
    # One process: both cores as intra-op threads (on a GPU, the host threads matter little).
    "${train[@]}" --threads 2 --out "$work/one" > "$work/one.log" 2>&1 || { tail -n 20 "$work/one.log"; exit 1; }
    rate="$(mean_rate "$work/one/train_log.csv")"
    echo "$label, $device $precision, one process, 2 threads: $rate images/s"
  else
    "$torchrun" --standalone --nproc_per_node="$ranks" --redirects 2 --tee 1 --log_dir "$work/torchrun" --no_python \
      "${train[@]}" --threads 1 --out "$work/ranks$ranks" > "$work/ranks$ranks.log" 2>&1 ||
      { tail -n 20 "$work/ranks$ranks.log"; exit 1; }
    rate="$(mean_rate "$work/ranks$ranks/train_log.csv")"
    echo "$label, $device $precision, $ranks ranks, 1 thread each: $rate images/s (all ranks)"
  fi
done

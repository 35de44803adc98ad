#!/usr/bin/env bash
# Training images per second on this machine for a model (default: the shipped one's config), one
# process and two ranks over Gloo (torchrun from Debian's python3-torch), from train_log.csv (the
# mean over the steps after the first two, which pay for allocation).
#   scripts/measure_training_throughput.sh [MODEL_YAML_OR_PRESET] [STEPS]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck source=scripts/build_layout.sh
source "$root/scripts/build_layout.sh"
if [ -z "${ENDODDC_BIN_DIR:-}" ]; then endoddc_load_layout "${ENDODDC_BUILD_DIR:-$root/build}"; fi
bin="${ENDODDC_BIN_DIR:-$ENDODDC_TOOLS_DIR}"
model="${1:-$root/config/model/cpu.yaml}"
steps="${2:-12}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
# The shipped run's config with this model, at the model's own input size (config/model/cpu.yaml:
# 128x160; the presets: 256x320), without validation.
height=256 width=320
case "$model" in *cpu.yaml) height=128 width=160 ;; esac
sed -e "s|^model: .*|model: $model|" -e "s|^  height: .*|  height: $height|" -e "s|^  width: .*|  width: $width|" \
  -e "s|^  val_frames: .*|  val_frames: 0|" "$root/config/train/shipped.yaml" > "$work/config.yaml"
config="$work/config.yaml"

mean_rate() {  # images/s over steps 3.. of a train_log.csv
  /usr/bin/python3 -c "import csv,sys; r=[float(x['images_per_s']) for x in csv.DictReader(open(sys.argv[1]))][2:]; print(f'{sum(r)/len(r):.3f}')" "$1"
}
"$bin/endoddc_train" --config "$config" --max-steps "$steps" \
  --threads 2 --out "$work/one" > /dev/null 2>&1
echo "one process, 2 threads: $(mean_rate "$work/one/train_log.csv") images/s"
torchrun --standalone --nproc_per_node=2 --redirects 2 --tee 1 --log_dir "$work/torchrun" --no_python \
  "$bin/endoddc_train" --config "$config" --max-steps "$steps" \
  --threads 1 --out "$work/two" > /dev/null 2>&1
echo "two ranks (Gloo), 1 thread each: $(mean_rate "$work/two/train_log.csv") images/s (all ranks)"

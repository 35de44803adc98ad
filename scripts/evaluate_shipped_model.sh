#!/usr/bin/env bash
# The README's tables for the shipped model (or WEIGHTS): scripts/evaluate_sensors.sh over every
# scene setting (default, randomized, each held-out setting and all of them together), every sensor
# pattern and 50 / 500 / 5000 / 50000 points, then the online self-check at each density (uniform
# points, default and all-held-out scenes).
#   scripts/evaluate_shipped_model.sh [OUT [endoddc_evaluate flags]]   (after a build; FRAMES=20 test
#                                                                     frames per split)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:-${TMPDIR:-/tmp}/endoddc_shipped_eval}"
if [ $# -gt 0 ]; then shift; fi
export FRAMES="${FRAMES:-20}"
"$root/scripts/evaluate_sensors.sh" "$out/sensors" "$@"
PATTERNS=uniform SETTINGS="default all" "$root/scripts/evaluate_sensors.sh" "$out/self_check" --self-check "$@"

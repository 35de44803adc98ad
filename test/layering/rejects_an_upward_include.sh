#!/usr/bin/env bash
# rejects_an_upward_include.sh CMAKE CHECK_SCRIPT LAYERS
# The layering check (cmake/check_layering.cmake) rejects a header of diffusion/ that includes
# model/ (a lower layer naming a higher one), names that header, and does not report the legal
# include of a file of model/.
set -euo pipefail
cmake="$1"
check="$2"
layers="$3"
tree="$(mktemp -d)"
trap 'rm -rf "$tree"' EXIT
mkdir -p "$tree/include/endoddc/diffusion" "$tree/src/core/model"
printf '#include "endoddc/model/model_options.h"\n' >"$tree/include/endoddc/diffusion/bad.h"
printf '#include "endoddc/diffusion/bad.h"\n' >"$tree/src/core/model/fine.cpp"
if out="$("$cmake" -DROOT="$tree" "-DLAYERS=$layers" -P "$check" 2>&1)"; then
  echo "the check accepted an upward include"
  exit 1
fi
grep -q 'include/endoddc/diffusion/bad.h: includes endoddc/model/' <<< "$out" || { echo "not reported: $out"; exit 1; }
if grep -q 'fine.cpp' <<< "$out"; then
  echo "a legal include was reported: $out"
  exit 1
fi

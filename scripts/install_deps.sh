#!/usr/bin/env bash
# The Debian 12 packages endoddc needs: exactly the keys package.xml names, each resolved through
# the repository's rosdep rules (rosdep/endoddc.yaml), plus the scripts' own build tools. Sourced by
# the other scripts; run directly, it installs them:
#   scripts/install_deps.sh            install what is missing
#   scripts/install_deps.sh --list     print the Debian packages, one a line, and install nothing

endoddc_deps_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

# What the scripts build with (scripts/run_tests.sh configures with Ninja); catkin_make needs only
# a compiler and CMake.
ENDODDC_SCRIPT_TOOLS=(cmake ninja-build g++ pkg-config)

# Every dependency key of package.xml (all dependency kinds), one a line, sorted and unique.
endoddc_package_keys() {
  grep -oE '<(buildtool_|buildtool_export_|build_|build_export_|exec_|test_|doc_)?depend>[^<]+</' \
    "$endoddc_deps_root/package.xml" | sed -E 's|^<[a-z_]+>||; s|</$||' | sort -u
}

# The Debian packages of one rosdep key (nothing, and status 1, for a key without a rule).
endoddc_debian_packages_of() {
  local line
  line="$(grep -E "^$1: " "$endoddc_deps_root/rosdep/endoddc.yaml")" || return 1
  echo "$line" | sed -E 's/.*bookworm: \[([^]]*)\].*/\1/' | tr -d ' ' | tr ',' '\n'
}

# The Debian packages of every key of package.xml; fails naming a key without a rule.
endoddc_package_debian_packages() {
  local key
  for key in $(endoddc_package_keys); do
    endoddc_debian_packages_of "$key" || { echo "endoddc: package.xml key '$key' has no rule in rosdep/endoddc.yaml" >&2; return 1; }
  done
}

endoddc_install_deps() {
  local resolved
  resolved="$(endoddc_package_debian_packages)" || return 1
  local missing=()
  local pkg
  for pkg in "${ENDODDC_SCRIPT_TOOLS[@]}" $resolved; do
    [[ "$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null)" == *"install ok installed"* ]] || missing+=("$pkg")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  echo "endoddc: installing ${#missing[@]} missing Debian packages: ${missing[*]}"
  local sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

if [ "${BASH_SOURCE[0]}" = "$0" ]; then
  set -euo pipefail
  if [ "${1:-}" = "--list" ]; then
    { printf '%s\n' "${ENDODDC_SCRIPT_TOOLS[@]}"; endoddc_package_debian_packages; } | sort -u
  else
    endoddc_install_deps
  fi
fi

#!/usr/bin/env bash
# dependencies_match_package_xml.sh ROOT "CATKIN COMPONENTS"
# package.xml, the rosdep rules and scripts/install_deps.sh agree: every key of package.xml has a
# Debian rule and every rule a key (none invented); every catkin component CMakeLists.txt finds is
# declared; and every Debian package the keys resolve to is installed (install_deps.sh installs
# exactly that list plus the scripts' build tools).
set -euo pipefail
root="$1"
components="$2"
# shellcheck source=scripts/install_deps.sh
source "$root/scripts/install_deps.sh"
failed=0
fail() { echo "FAIL: $*"; failed=1; }
# Membership tests read here-strings, not pipes: `echo ... | grep -q` under pipefail fails at random
# when grep stops reading at its match before echo has written everything (SIGPIPE).

keys="$(endoddc_package_keys)"
rules="$(grep -oE '^[A-Za-z0-9_.-]+:' "$root/rosdep/endoddc.yaml" | tr -d ':' | sort -u)"
for key in $keys; do
  grep -qx "$key" <<< "$rules" || fail "package.xml names '$key', which has no rule in rosdep/endoddc.yaml"
done
for rule in $rules; do
  grep -qx "$rule" <<< "$keys" || fail "rosdep/endoddc.yaml has a rule for '$rule', which package.xml does not name"
done
for component in catkin message_generation $components; do
  grep -qx "$component" <<< "$keys" || fail "CMakeLists.txt finds '$component', which package.xml does not declare"
done
# A key used only by tests must not be a build or run dependency, and the other way round.
test_only="$(grep -oE '<test_depend>[^<]+' "$root/package.xml" | sed 's/<test_depend>//')"
grep -qx depth_image_proc <<< "$test_only" || fail "depth_image_proc is used by the rostest only: a test_depend"

resolved="$(endoddc_package_debian_packages)"
[ -n "$resolved" ] || fail "package.xml resolves to no Debian package"
for pkg in $resolved "${ENDODDC_SCRIPT_TOOLS[@]}"; do
  [[ "$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null)" == *"install ok installed"* ]] ||
    fail "Debian package '$pkg' (from package.xml) is not installed: scripts/install_deps.sh did not install it"
done
listed="$(bash "$root/scripts/install_deps.sh" --list)"
expected="$( { echo "$resolved"; printf '%s\n' "${ENDODDC_SCRIPT_TOOLS[@]}"; } | sort -u)"
[ "$listed" = "$expected" ] || fail "install_deps.sh --list differs from package.xml's packages plus the build tools"
[ "$failed" -eq 0 ] && echo "package.xml: $(echo "$keys" | wc -l) keys, $(echo "$resolved" | sort -u | wc -l) Debian packages, all declared and installed"
exit "$failed"

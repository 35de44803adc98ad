#!/usr/bin/env bash
# run_as_junit.sh NAME RESULT_XML COMMAND [ARGS...]
# Runs a test that is a command, not a gtest binary, and records its outcome as a JUnit file of one
# test case, so that catkin's run_tests and catkin_test_results report it beside the gtests. Exits
# with the command's status; its output goes to the terminal and, on failure, into the file.
set -uo pipefail
name="$1"
xml="$2"
shift 2
log="$(mktemp)"
trap 'rm -f "$log"' EXIT
started=$(date +%s.%N)
"$@" 2>&1 | tee "$log"
status=${PIPESTATUS[0]}
elapsed=$(awk -v a="$started" -v b="$(date +%s.%N)" 'BEGIN { printf "%.3f", b - a }')
mkdir -p "$(dirname "$xml")"
escape() { sed -e 's/&/\&amp;/g' -e 's/</\&lt;/g' -e 's/>/\&gt;/g' -e 's/"/\&quot;/g' | tr -d '\000-\010\013\014\016-\037'; }
{
  echo '<?xml version="1.0" encoding="UTF-8"?>'
  echo "<testsuite name=\"$name\" tests=\"1\" failures=\"$([ "$status" -eq 0 ] && echo 0 || echo 1)\" errors=\"0\" time=\"$elapsed\">"
  echo "  <testcase classname=\"endoddc.$name\" name=\"$name\" time=\"$elapsed\">"
  if [ "$status" -ne 0 ]; then
    echo "    <failure message=\"exit status $status\">"
    tail -c 65536 "$log" | escape
    echo "    </failure>"
  fi
  echo "  </testcase>"
  echo "</testsuite>"
} >"$xml"
exit "$status"

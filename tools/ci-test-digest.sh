#!/usr/bin/env bash
# After a failed ctest run: for each failed test, the lines of its output that say
# why (gtest's failure lines and the few after each, sanitizer reports' first and
# SUMMARY lines, Python's errors, the test's own "[ stats" lines, the failed cases of a
# shard; for a test with none, a timeout: the last case it started and its last 4
# lines), at most 14 a test and 6 tests, each line prefixed
# "ci: why ". A CI log is often read from its end: there the summary
# ctest prints names the failed tests but not what failed in them.
#   tools/ci-test-digest.sh BUILD_DIR
set -uo pipefail
dir=${1:?build directory}
failed="$dir/Testing/Temporary/LastTestsFailed.log"
log="$dir/Testing/Temporary/LastTest.log"
[ -s "$failed" ] && [ -r "$log" ] || exit 0
# ctest leaves the list of an earlier run in place when nothing failed in this one.
[ $(($(stat -c %Y "$log") - $(stat -c %Y "$failed"))) -le 60 ] || exit 0
n=0
while IFS= read -r entry; do
  name=${entry#*:}
  n=$((n + 1))
  if [ "$n" -gt 6 ]; then
    echo "ci: why: $(($(wc -l < "$failed") - 6)) more failed tests (their output is above)"
    break
  fi
  echo "ci: why $name:"
  # The test's output in LastTest.log: after "N/M Testing: NAME", from "Output:" to "<end of output>".
  name="$name" awk '
    BEGIN { name = ENVIRON["name"] }
    $0 ~ /^[0-9]+\/[0-9]+ Testing: / { sub(/^[0-9]+\/[0-9]+ Testing: /, ""); inside = ($0 == name); out = 0; next }
    # CTest writes the marker right after the output: glued to its last line when a
    # test was killed mid-line (a timeout).
    /<end of output>$/ {
      if (out) { sub(/<end of output>$/, ""); if ($0 !~ /^[ \t\r]*$/) tail[++n % 4] = $0 }
      inside = 0; out = 0; next
    }
    # A shard runs many cases: name the failed ones (the result line, with its time;
    # the summary repeats them without) and remember the last one started (a hang).
    out && /^\[  FAILED  \] .* \([0-9]+ ms\)[ \t\r]*$/ { left = 0; shown++; print; next }
    out && /^\[ RUN      \] / { run = $0 }
    out && /^\[  FAILED  \]|FAILED TESTS?$/ { next }
    inside && !out && /^Output:$/ { out = 1; getline; next }
    !out { next }
    / Failure$|^\[ stats|ERROR: (Address|Leak|Thread|UndefinedBehavior)Sanitizer|WARNING: ThreadSanitizer|^SUMMARY: |runtime error:|Segmentation fault|Aborted|terminate called|Error|FAIL/ { left = 4; shown++; print; next }
    left > 0 && !/^[ \t\r]*$/ { left--; print; next }
    !/^[ \t\r]*$/ { tail[++n % 4] = $0 }
    END {
      if (!shown) {
        if (run != "") print "(last case started) " run
        for (i = n - 3; i <= n; i++) if (i > 0) print "(last output) " tail[i % 4]
      }
    }
  ' "$log" | head -n 14 | sed 's/^/ci: why   /'
done < "$failed"

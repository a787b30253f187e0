#!/usr/bin/env bash
# After a failed ctest run: for each failed test, the lines of its output that say
# why (gtest's failure lines and the few after each, sanitizer reports' first and
# SUMMARY lines, Python's errors, the test's own "[ stats" lines, the failed cases of a
# shard and first the case it was in when its output ended (a hang, a sanitizer's
# abort); for a test with nothing else, its last 4 lines), at most 14 a test and 6
# tests, each line prefixed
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
    # What a case prints is held until its result: dropped if it passed.
    function keep(line) { if (run != "") held[++nh] = line; else kept[++nk] = line }
    function flush(   i) { for (i = 1; i <= nh; i++) kept[++nk] = held[i]; nh = 0 }
    BEGIN { name = ENVIRON["name"] }
    $0 ~ /^[0-9]+\/[0-9]+ Testing: / { sub(/^[0-9]+\/[0-9]+ Testing: /, ""); inside = ($0 == name); out = 0; next }
    # CTest writes the marker right after the output: glued to its last line when a
    # test was killed mid-line (a timeout).
    /<end of output>$/ {
      if (out) { sub(/<end of output>$/, ""); if ($0 !~ /^[ \t\r]*$/) tail[++n % 4] = $0 }
      inside = 0; out = 0; next
    }
    inside && !out && /^Output:$/ { out = 1; getline; next }
    !out { next }
    # A shard runs many cases: the case in progress (a report or a hang inside it has
    # no result line after it), and the failed ones by their result line (with its
    # time; the summary repeats them without). A passing case adds nothing, whatever
    # its name.
    /^\[ RUN      \] / { flush(); run = $0; sub(/^\[ RUN      \] /, "", run); left = 0; next }
    /^\[       OK \] |^\[  SKIPPED \] / { run = ""; nh = 0; left = 0; next }
    /^\[  FAILED  \] .* \([0-9]+ ms\)[ \t\r]*$/ { flush(); run = ""; left = 0; keep($0); next }
    /^\[  FAILED  \]|FAILED TESTS?$/ { next }
    / Failure$|^\[ stats|ERROR: (Address|Leak|Thread|UndefinedBehavior)Sanitizer|WARNING: ThreadSanitizer|^SUMMARY: |runtime error:|Segmentation fault|Aborted|terminate called|Error|FAIL/ { left = 4; keep($0); next }
    left > 0 && !/^[ \t\r]*$/ { left--; keep($0); next }
    !/^[ \t\r]*$/ { tail[++n % 4] = $0 }
    END {
      if (run != "") print "(in case, unfinished) " run
      flush()
      for (i = 1; i <= nk; i++) print kept[i]
      if (!nk) for (i = n - 3; i <= n; i++) if (i > 0) print "(last output) " tail[i % 4]
    }
  ' "$log" | head -n 14 | sed 's/^/ci: why   /'
done < "$failed"

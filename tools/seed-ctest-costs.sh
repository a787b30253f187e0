#!/usr/bin/env bash
# Gives a build directory that has run no tests yet CTest's cost data of an earlier
# run (tools/ctest-costs/NAME.txt: "test runs seconds" lines, in the build NAME on
# the 2-core development machine: default.txt the tests of 2 s or more, asan.txt and
# tsan.txt every shard of an asan-ci or tsan-ci run), so that `ctest -j N` starts
# the longest tests first instead of in the order they were declared. Without it a
# fresh clone (CI) runs the VM, web and ctl tests, which come last and take minutes,
# as the tail of the run with one job slot busy. A directory with its own cost data
# keeps it (CTest updates that after every run); only the order of the tests changes.
# Left out of default.txt: vm.depthcued_usb, which must run alone (PROCESSORS 2,
# tests/usb/CMakeLists.txt): without a cost it comes at the end, where it is alone.
#   tools/seed-ctest-costs.sh NAME BUILD_DIR
set -euo pipefail
cd "$(dirname "$0")/.."
name=${1:?which costs (tools/ctest-costs/NAME.txt)}
dir=${2:?build directory}
costs="tools/ctest-costs/$name.txt"
target="$dir/Testing/Temporary/CTestCostData.txt"
[ -r "$costs" ] || exit 0
[ -e "$target" ] && exit 0
mkdir -p "$(dirname "$target")"
{ cat "$costs"; echo "---"; } > "$target"

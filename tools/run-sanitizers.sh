#!/usr/bin/env bash
# Builds the tests under the sanitizers and runs them (docs/SECURITY.md, "Sanitizers"):
#   asan  AddressSanitizer + UndefinedBehaviorSanitizer: the unit and integration tests
#         (every CTest test but the VM, GPU, fuzz and Python ones), in build-asan
#   tsan  ThreadSanitizer: the service, host SDK, protocol, stream hub and capture
#         tests (labels device, host, protocol, capture, aravis, concurrency), in build-tsan
# Each is a configure, build and test preset of CMakePresets.json. With --ci, the build
# and test presets asan-ci and tsan-ci: what CI runs (.ci/run) within its time budget,
# the same less the depthcue-ctl end-to-end tests and the soak under asan and the
# protocol tests (and a few slow ones) under tsan; each builds only what its tests need.
# Any finding fails the run: ASan, UBSan and TSan stop the process at the first report
# (halt_on_error) with a non-zero exit status, LeakSanitizer exits non-zero at the end.
#   tools/run-sanitizers.sh                  # both
#   tools/run-sanitizers.sh --ci             # both, as CI runs them
#   tools/run-sanitizers.sh tsan [-R device]   # one, extra ctest arguments after it (tests are shards: GTEST_FILTER=StreamHub.* picks cases)
#   tools/run-sanitizers.sh --ci --build     # only the set-up and builds (--test: only the tests)
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/ci-step.sh
suffix=""
phase=all
while [ "$#" -gt 0 ]; do
  case "$1" in
    --ci) suffix="-ci" ;;
    --build | --test) phase=${1#--} ;;
    *) break ;;
  esac
  shift
done
presets=(asan tsan)
if [ "$#" -gt 0 ] && { [ "$1" = asan ] || [ "$1" = tsan ]; }; then
  presets=("$1")
  shift
fi
[ "$phase" != test ] && ci_step setup bash tools/setup.sh
for preset in "${presets[@]}"; do
  if [ "$phase" != test ]; then
    ci_step "$preset-configure" cmake --preset "$preset"
    # Only the test executables (and the programs they start): the build presets name
    # the aggregate targets of tests/CMakeLists.txt (the -ci ones: fewer of them).
    ci_step "$preset$suffix-build" cmake --build --preset "$preset$suffix" -j "$(nproc)"
  fi
  if [ "$phase" != build ]; then
    bash tools/seed-ctest-costs.sh "$preset" "build-$preset"  # the longest tests first
    # A failure ends with why each failed test failed (tools/ci-test-digest.sh).
    ci_step "$preset$suffix-tests" ctest --preset "$preset$suffix" "$@" || {
      rc=$?
      bash tools/ci-test-digest.sh "build-$preset"
      exit "$rc"
    }
  fi
done

#!/usr/bin/env bash
# Builds the tests under the sanitizers and runs them (docs/SECURITY.md, "Sanitizers"):
#   asan  AddressSanitizer + UndefinedBehaviorSanitizer: the unit and integration tests
#         (every CTest test but the VM, GPU, fuzz and Python ones), in build-asan
#   tsan  ThreadSanitizer: the service, host SDK, protocol, stream hub and capture
#         tests (labels device, host, protocol, capture, aravis, concurrency), in build-tsan
# Each is a configure, build and test preset of CMakePresets.json. With --ci, the test
# presets asan-ci and tsan-ci: what CI runs (.ci/run) within its time budget, the same
# less the depthcue-ctl end-to-end tests and the soak under asan and the protocol tests
# (and a few slow ones) under tsan; tsan-ci builds only what its tests need.
# Any finding fails the run: ASan, UBSan and TSan stop the process at the first report
# (halt_on_error) with a non-zero exit status, LeakSanitizer exits non-zero at the end.
#   tools/run-sanitizers.sh                  # both
#   tools/run-sanitizers.sh --ci             # both, as CI runs them
#   tools/run-sanitizers.sh tsan [-R Hub]    # one, extra ctest arguments after it
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
suffix=""
if [ "${1:-}" = --ci ]; then
  suffix="-ci"
  shift
fi
presets=(asan tsan)
if [ "$#" -gt 0 ] && { [ "$1" = asan ] || [ "$1" = tsan ]; }; then
  presets=("$1")
  shift
fi
for preset in "${presets[@]}"; do
  start=$(date +%s)
  cmake --preset "$preset"
  # Only the test executables (and the programs they start): the build presets name
  # the aggregate targets of tests/CMakeLists.txt (tsan-ci: fewer of them).
  build="$preset"
  [ "$preset$suffix" = tsan-ci ] && build=tsan-ci
  cmake --build --preset "$build" -j "$(nproc)"
  built=$(date +%s)
  ctest --preset "$preset$suffix" "$@"
  echo "sanitizers: $preset$suffix: build $((built - start)) s, tests $(($(date +%s) - built)) s"
done

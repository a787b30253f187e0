#!/usr/bin/env bash
# Builds the tests under the sanitizers and runs them (docs/SECURITY.md, "Sanitizers"):
#   asan  AddressSanitizer + UndefinedBehaviorSanitizer: the unit and integration tests
#         (every CTest test but the VM, GPU and fuzz ones), in build-asan
#   tsan  ThreadSanitizer: the service, host SDK, protocol, stream hub and capture
#         tests (labels device, host, protocol, capture, aravis), in build-tsan
# Each is a configure, build and test preset of CMakePresets.json; CI runs both
# after tools/run-tests.sh.
#   tools/run-sanitizers.sh                  # both
#   tools/run-sanitizers.sh tsan [-R Hub]    # one, extra ctest arguments after it
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
presets=(asan tsan)
if [ "$#" -gt 0 ] && { [ "$1" = asan ] || [ "$1" = tsan ]; }; then
  presets=("$1")
  shift
fi
for preset in "${presets[@]}"; do
  start=$(date +%s)
  cmake --preset "$preset"
  # Only the test executables (and the programs they start): the build presets name
  # the aggregate targets of tests/CMakeLists.txt.
  cmake --build --preset "$preset" -j "$(nproc)"
  built=$(date +%s)
  ctest --preset "$preset" "$@"
  echo "sanitizers: $preset: build $((built - start)) s, tests $(($(date +%s) - built)) s"
done

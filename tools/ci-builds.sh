#!/usr/bin/env bash
# The builds of CI's later steps, one after the other, at the lowest priority the
# scheduler has (SCHED_IDLE, and nice 19 where chrt is missing): .ci/run starts
# this in the background while the main tests run, so that the builds take only the
# CPU the tests leave while they wait on sockets, clocks and child processes.
# Each build's output goes to build-ci/NAME.log; build-ci/NAME.done or
# build-ci/NAME.failed says how it ended (a failed build ends this script).
#   tools/ci-builds.sh        # asan-build, tsan-build, fuzz-build, arm64-build
# (arm64-build: only where .ci/run installed its packages, tools/ci-arm64.sh packages).
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p build-ci
low=(nice -n 19)
if chrt --idle 0 true 2>/dev/null; then
  low=(chrt --idle 0 nice -n 19)
fi
build() {
  local name=$1
  shift
  if "${low[@]}" "$@" > "build-ci/$name.log" 2>&1; then
    touch "build-ci/$name.done"
  else
    touch "build-ci/$name.failed"
    exit 1
  fi
}
build asan-build bash tools/run-sanitizers.sh --ci --build asan
build tsan-build bash tools/run-sanitizers.sh --ci --build tsan
build fuzz-build bash tools/run-fuzz.sh --build
case " ${DEPTHCUE_CI_SKIP:-} " in
  *" arm64 "*) ;;
  *) [ -e build-ci/arm64-packages.failed ] || build arm64-build bash tools/ci-arm64.sh build ;;
esac

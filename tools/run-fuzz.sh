#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (ASan + UBSan + coverage) in a build dir
# of their own and runs each for a bounded time (docs/FUZZING.md). CI runs it
# after tools/run-tests.sh.
#   tools/run-fuzz.sh [extra ctest arguments, e.g. -R framing]
#   DEPTHCUE_FUZZ_SECONDS=60 tools/run-fuzz.sh    # longer per target (default 15)
#   DEPTHCUE_FUZZ_BUILD_DIR=build-fuzz            # where it builds (the default)
#   tools/run-fuzz.sh --build | --test [...]      # only the set-up and build, or only the run
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/ci-step.sh
phase=all
case "${1:-}" in --build | --test) phase=${1#--}; shift ;; esac
dir="${DEPTHCUE_FUZZ_BUILD_DIR:-build-fuzz}"
if [ "$phase" != test ]; then
  ci_step setup bash tools/setup.sh
  CC=clang CXX=clang++ ci_step fuzz-configure cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DDEPTHCUE_CUDA=OFF -DDEPTHCUE_FUZZ=ON -DDEPTHCUE_FUZZ_SECONDS="${DEPTHCUE_FUZZ_SECONDS:-15}"
  # Only the fuzz targets and the libraries they link (the rest of the project is
  # not what this build is for).
  ci_step fuzz-build cmake --build "$dir" --target depthcue_fuzzers -j "$(nproc)"
fi
if [ "$phase" != build ]; then
  # A target fuzzes on one core for DEPTHCUE_FUZZ_SECONDS: as many at once as there
  # are cores, each with a core of its own (the same executions as one after the
  # other, in (number of targets) x DEPTHCUE_FUZZ_SECONDS / cores).
  ci_step fuzz-run ctest --test-dir "$dir" -L '^fuzz$' --output-on-failure -j "$(nproc)" "$@"
fi

#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (ASan + UBSan + coverage) in a build dir
# of their own and runs each for a bounded time (docs/FUZZING.md). CI runs it
# after tools/run-tests.sh.
#   tools/run-fuzz.sh [extra ctest arguments, e.g. -R framing]
#   DEPTHCUE_FUZZ_SECONDS=60 tools/run-fuzz.sh    # longer per target (default 15)
#   DEPTHCUE_FUZZ_BUILD_DIR=build-fuzz            # where it builds (the default)
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
dir="${DEPTHCUE_FUZZ_BUILD_DIR:-build-fuzz}"
CC=clang CXX=clang++ cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DDEPTHCUE_CUDA=OFF -DDEPTHCUE_FUZZ=ON -DDEPTHCUE_FUZZ_SECONDS="${DEPTHCUE_FUZZ_SECONDS:-15}"
# Only the fuzz targets and the libraries they link (the rest of the project is
# not what this build is for).
cmake --build "$dir" --target depthcue_fuzzers -j "$(nproc)"
# One target after the other: about (number of targets) x DEPTHCUE_FUZZ_SECONDS.
ctest --test-dir "$dir" -L '^fuzz$' --output-on-failure "$@"

#!/usr/bin/env bash
# Installs what is missing, configures, builds (CUDA included where nvcc is
# found) and runs every test. The README's test command; CI runs it too.
#   tools/run-tests.sh [extra ctest arguments, e.g. -L vm or -R Params]
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/setup.sh
cmake --preset default
cmake --build --preset default -j "$(nproc)"
# GPU tests skip themselves where no GPU is present; everything else must pass.
ctest --preset default "$@"

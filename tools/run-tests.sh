#!/usr/bin/env bash
# Installs what is missing, configures, builds (CUDA included where nvcc is
# found) and runs every test. The README's test command; CI runs it too.
#   tools/run-tests.sh [extra ctest arguments, e.g. -L vm or -R Params]
#   tools/run-tests.sh --build | --test [...]   # only the set-up and build, or only the tests
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/ci-step.sh
phase=all
case "${1:-}" in --build | --test) phase=${1#--}; shift ;; esac
if [ "$phase" != test ]; then
  ci_step setup bash tools/setup.sh
  ci_step main-configure cmake --preset default
  ci_step main-build cmake --build --preset default -j "$(nproc)"
fi
if [ "$phase" != build ]; then
  # GPU tests skip themselves where no GPU is present; everything else must pass.
  bash tools/seed-ctest-costs.sh default build  # the longest tests first (a fresh clone has no costs)
  # A failure ends with why each failed test failed (tools/ci-test-digest.sh).
  ci_step main-tests ctest --preset default "$@" || { rc=$?; bash tools/ci-test-digest.sh build; exit "$rc"; }
fi

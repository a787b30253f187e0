#!/usr/bin/env bash
# CI's aarch64 step (.ci/run): the cross build and its qemu-user tests
# (tools/cross-arm64.sh, docs/ARCHITECTURE.md "Build variants"), as three timed steps
# (tools/ci-step.sh): the packages (the arm64 architecture, the cross compilers,
# qemu-user, the arm64 -dev packages), the build (configure, then only the targets
# the tests of the label qemu need plus depthcued and depthcue-ctl: the build preset
# arm64-ci) and the tests (ctest --preset arm64, through qemu-aarch64).
# DEPTHCUE_CI_SKIP="arm64" in .ci/run skips it all.
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/ci-step.sh
ci_step arm64-packages bash tools/cross-arm64.sh packages
ci_step arm64-build bash tools/cross-arm64.sh --ci configure build
ci_step arm64-tests bash tools/cross-arm64.sh test

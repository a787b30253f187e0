#!/usr/bin/env bash
# CI's aarch64 steps (.ci/run): the cross build and its qemu-user tests
# (tools/cross-arm64.sh, docs/ARCHITECTURE.md "Build variants"), as three timed steps
# (tools/ci-step.sh): the packages (the arm64 architecture, the cross compilers,
# qemu-user, the arm64 -dev packages), the build (configure with CI's subset of the
# qemu tests, the libraries', then only the targets they need plus depthcued and
# depthcue-ctl: the build preset arm64-ci) and the tests (ctest --preset arm64,
# through qemu-aarch64).
#   tools/ci-arm64.sh                       # all three, one after the other
#   tools/ci-arm64.sh packages|build|tests  # one: .ci/run installs the packages before the
#                                           # tests start, builds beside them
#                                           # (tools/ci-builds.sh) and tests at the end
# DEPTHCUE_CI_SKIP="arm64" in .ci/run skips it all.
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/ci-step.sh
case " ${DEPTHCUE_CI_SKIP:-} " in
  *" arm64 "*) echo "ci: step arm64${1:+ $1} skipped (DEPTHCUE_CI_SKIP)"; exit 0 ;;
esac
phase=${1:-all}
case "$phase" in
  all | packages | build | tests) ;;
  *) echo "ci-arm64: unknown phase '$phase' (packages, build, tests)" >&2; exit 2 ;;
esac
if [ "$phase" = all ] || [ "$phase" = packages ]; then
  ci_step arm64-packages bash tools/cross-arm64.sh packages
fi
if [ "$phase" = all ] || [ "$phase" = build ]; then
  ci_step arm64-build bash tools/cross-arm64.sh --ci configure build
fi
if [ "$phase" = all ] || [ "$phase" = tests ]; then
  ci_step arm64-tests bash tools/cross-arm64.sh test
fi

#!/usr/bin/env bash
# CI: the Debian packages of CI's build (build/, made by tools/run-tests.sh) and
# their clean-root test (docs/PACKAGING.md): tools/package.sh (cpack, lintian),
# then tests/deb/clean_root_test.sh (a fresh mmdebstrap bookworm root from
# Debian's mirror: nothing is cached between runs). Budget: 4 min in all.
#   tools/ci-deb.sh [BUILD]       (default: build)
# DEPTHCUE_SKIP_DEB=1 skips it.
set -euo pipefail
cd "$(dirname "$0")/.."
[ "${DEPTHCUE_SKIP_DEB:-0}" = 1 ] && { echo "ci-deb: skipped (DEPTHCUE_SKIP_DEB=1)"; exit 0; }
BUILD=${1:-build}
TIMEFORMAT='%R s wall, %U s user + %S s system CPU'
echo "ci-deb: packages of $BUILD"
time bash tools/package.sh "$BUILD"
echo "ci-deb: the clean-root test"
time bash tests/deb/clean_root_test.sh "$BUILD/packages"

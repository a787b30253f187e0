#!/usr/bin/env bash
# The aarch64 cross build (docs/ARCHITECTURE.md, "Build variants"): installs Debian's
# cross compilers, qemu-user and the arm64 multiarch -dev packages, configures the preset
# arm64 (build-arm64, cmake/toolchains/aarch64-linux-gnu.cmake), builds, and runs the
# tests of the label qemu through qemu-user (no binfmt_misc needed).
#   tools/cross-arm64.sh [--ci] [packages] [configure] [build] [test] [-- CTEST_ARGS]
# The phases named, in that order; none named: all four. --ci configures CI's subset
# of the qemu tests (DEPTHCUE_EMULATOR_CI_TESTS, cmake/DepthcueCross.cmake: the
# libraries' tests, not the service's and the host SDK's) and builds only what they
# need, plus depthcued and depthcue-ctl (the build preset arm64-ci); without it, every
# qemu test and everything the preset configures.
#   tools/cross-arm64.sh                        the whole aarch64 build and its tests
#   tools/cross-arm64.sh test -- -R Service     only tests, only some
# DEPTHCUE_SKIP_SETUP=1 skips the packages phase (a machine that has them);
# DEPTHCUE_JOBS=N builds with N jobs (default: one a core).
set -euo pipefail
cd "$(dirname "$0")/.."

build_preset=arm64
configure_args=(-DDEPTHCUE_EMULATOR_TESTS_SUBSET=all)  # every qemu test (cmake/DepthcueCross.cmake)
phases=()
ctest_args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --ci) build_preset=arm64-ci; configure_args=(-DDEPTHCUE_EMULATOR_TESTS_SUBSET=ci) ;;
    packages|configure|build|test) phases+=("$1") ;;
    --) shift; ctest_args=("$@"); break ;;
    *) echo "cross-arm64: unknown argument '$1' (--ci, packages, configure, build, test, -- CTEST_ARGS)" >&2; exit 2 ;;
  esac
  shift
done
[ "${#phases[@]}" -gt 0 ] || phases=(packages configure build test)
wants() { case " ${phases[*]} " in *" $1 "*) return 0 ;; esac; return 1; }

# What the arm64 side needs. Every arm64 -dev package here is Multi-Arch: same, so it
# installs beside its amd64 twin (apt keeps the two at one version). Not here, because
# they cannot be co-installed on Debian 12 or cost too much of CI's time (the preset
# turns the component off or the build skips it, docs/ARCHITECTURE.md):
#   libopencv-dev (not Multi-Arch: it would remove the amd64 one), python3-dev (would
#   remove clang-tidy and others), libgstreamer-plugins-base1.0-dev (would remove the
#   amd64 one); libaravis-dev, libavcodec-dev and libx264-dev co-install but add some
#   80 MB and 150 packages.
HOST_PACKAGES=(
  crossbuild-essential-arm64   # aarch64-linux-gnu-gcc/g++ and the target's libc, libstdc++
  qemu-user                    # qemu-aarch64: runs the tests (CMAKE_CROSSCOMPILING_EMULATOR)
  protobuf-compiler            # the build machine's protoc (same version as libprotobuf-dev:arm64)
  libcli11-dev nlohmann-json3-dev  # header-only, Architecture: all
  cmake ninja-build pkg-config
)
TARGET_PACKAGES=(
  libprotobuf-dev              # the control protocol
  libspdlog-dev                # the device service's log
  libssl-dev                   # HMAC of the authenticated handshake
  libcpp-httplib-dev           # depthcued --web
  libusb-1.0-0-dev             # the host's USB transport
  libturbojpeg0-dev libjpeg-dev  # JPEG streams
  libsystemd-dev               # depthcued's sd_notify readiness and watchdog
  libgtest-dev libgmock-dev    # the tests
  libgomp1                     # OpenMP's runtime where qemu-user looks for it (the multiarch root)
)

if wants packages && [ "${DEPTHCUE_SKIP_SETUP:-0}" != 1 ]; then
  SUDO=""
  if [ "$(id -u)" != 0 ]; then SUDO=sudo; fi
  export DEBIAN_FRONTEND=noninteractive
  wanted=("${HOST_PACKAGES[@]}")
  for p in "${TARGET_PACKAGES[@]}"; do wanted+=("$p:arm64"); done
  missing=()
  for p in "${wanted[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
      missing+=("$p")
    fi
  done
  if [ "${#missing[@]}" -gt 0 ]; then
    if ! dpkg --print-foreign-architectures | grep -qx arm64; then
      echo "cross-arm64: adding the dpkg architecture arm64"
      $SUDO dpkg --add-architecture arm64
    fi
    $SUDO apt-get update -qq
    # Never trade a package of this machine for an arm64 one: refuse if apt would remove
    # anything (a -dev package that is not Multi-Arch: same conflicts with its twin).
    removals=$(apt-get install -s --no-install-recommends "${missing[@]}" | sed -n 's/^Remv \([^ ]*\).*/\1/p')
    if [ -n "$removals" ]; then
      echo "cross-arm64: installing ${missing[*]} would remove: $removals; not installing" >&2
      exit 1
    fi
    echo "cross-arm64: installing ${missing[*]}"
    $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
  else
    echo "cross-arm64: all ${#wanted[@]} packages already installed"
  fi
fi

if wants configure; then cmake --preset arm64 "${configure_args[@]}"; fi
if wants build; then cmake --build --preset "$build_preset" -j "${DEPTHCUE_JOBS:-$(nproc)}"; fi
if wants test; then
  bash tools/seed-ctest-costs.sh arm64 build-arm64  # the longest tests first
  ctest --preset arm64 "${ctest_args[@]}" || { rc=$?; bash tools/ci-test-digest.sh build-arm64; exit "$rc"; }
fi

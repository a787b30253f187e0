#!/usr/bin/env bash
# Installs every Debian package depthcue needs to build, test and run (idempotent).
# Usage: tools/setup.sh            (as root, or with sudo available)
# Set DEPTHCUE_SKIP_SETUP=1 to skip (e.g. on a machine that is already set up).
set -euo pipefail
[ "${DEPTHCUE_SKIP_SETUP:-0}" = 1 ] && exit 0

PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  libopencv-dev                     # image I/O, calibration, rectification, StereoSGBM
  protobuf-compiler libprotobuf-dev # control protocol, JSON config
  libaravis-dev aravis-tools        # GigE Vision capture, fake camera in tests
  libusb-1.0-0-dev                  # USB transport (host side)
  libturbojpeg0-dev libjpeg-dev     # JPEG encode/decode
  libx264-dev libavcodec-dev libswscale-dev libyuv-dev  # H.264 stream codec: x264 encodes, libavcodec decodes, libyuv converts RGB <-> 4:2:0
  libcli11-dev libspdlog-dev nlohmann-json3-dev libssl-dev
  libsystemd-dev                    # depthcued's sd_notify: Type=notify readiness, status and watchdog pings (device/service)
  lintian mmdebstrap                # the Debian packages' checks and their clean-root test (tools/package.sh, tools/ci-deb.sh)
  libcpp-httplib-dev                # the set-up page of depthcued --web (device/web: cpp-httplib HTTP server)
  chromium chromium-driver python3-selenium  # its browser test (CTest web.browser: headless Chromium through chromedriver)
  libgstreamer1.0-dev libgstreamer-plugins-base1.0-dev  # GStreamer plugin libgstdepthcue.so (host/gst: depthcuesrc)
  gstreamer1.0-tools gstreamer1.0-plugins-base gstreamer1.0-plugins-good  # its tests: gst-launch/inspect-1.0, appsink, jpegdec, videoconvert, multifilesink
  gstreamer1.0-libav                # and avdec_h264, which decodes depthcuesrc codec=h264 in them
  libgtest-dev libgmock-dev libbenchmark-dev
  python3-dev pybind11-dev python3-pybind11 python3-numpy  # Python bindings (host/python: the package depthcue)
  python3-pytest                    # their tests (CTest python.pytest)
  clang libclang-rt-14-dev          # fuzz targets (tools/run-fuzz.sh): libFuzzer, ASan, UBSan
  iproute2                          # network namespaces for multi-camera tests
  qemu-system-x86 busybox-static cpio kmod v4l-utils  # VM tests (tests/vm): Debian's kernel under TCG, real V4L2
)
# The aarch64 cross build's packages (the cross compilers, qemu-user, arm64 -dev
# packages) are tools/cross-arm64.sh's: they need the dpkg architecture arm64, which
# only that build adds.

SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO=sudo; fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ "${#missing[@]}" -eq 0 ]; then
  echo "setup: all ${#PACKAGES[@]} packages already installed"
  exit 0
fi
echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "setup: done"

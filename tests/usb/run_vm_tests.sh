#!/usr/bin/env bash
# Runs the USB tests in the VM (tests/vm): prepares the harness if needed, boots
# Debian's kernel with the usb module group (dummy_hcd, libcomposite, usb_f_fs)
# and runs tests/usb/in_vm.sh there, which runs the test programs of BUILD.
#
# Usage: tests/usb/run_vm_tests.sh --build BUILD --cache DIR --out DIR
#                                  [--speed high|super] [--bench-mib N] [-- GTEST_ARGS...]
#   --speed      dummy_hcd's link: high (480 Mbit/s, its default) or super (5 Gbit/s)
#   --bench-mib  MiB per direction and configuration in the throughput test (default 16)
# Exit status: the tests' (0 all passed), 77 when this machine cannot run the VM
# (skipped, the reason printed), 1 when the harness failed (its step named).
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
SRC="$(cd "$HERE/../.." && pwd)"
BUILD="" CACHE="" OUT="" SPEED=high BENCH_MIB=16
while [ $# -gt 0 ]; do
  case "$1" in
    --build) BUILD="$2"; shift 2 ;;
    --cache) CACHE="$2"; shift 2 ;;
    --out) OUT="$2"; shift 2 ;;
    --speed) SPEED="$2"; shift 2 ;;
    --bench-mib) BENCH_MIB="$2"; shift 2 ;;
    --) shift; break ;;
    -h|--help) sed -n '2,13p' "$0"; exit 0 ;;
    *) echo "usb vm: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
[ -n "$BUILD" ] && [ -n "$CACHE" ] && [ -n "$OUT" ] || { sed -n '2,13p' "$0" >&2; exit 2; }
case "$SPEED" in high|super) ;; *) echo "usb vm: --speed must be high or super" >&2; exit 2 ;; esac
BUILD="$(cd "$BUILD" && pwd)"

if [ "$(uname -m)" != x86_64 ]; then
  echo "usb vm: skipped: the VM boots Debian's amd64 kernel and needs an x86_64 machine (this is $(uname -m))"
  exit 77
fi
if ! command -v qemu-system-x86_64 >/dev/null 2>&1; then
  echo "usb vm: skipped: qemu-system-x86_64 is not installed (tools/setup.sh installs it)"
  exit 77
fi
for b in depthcue_usb_vm_tests depthcue_usb_probe; do
  [ -x "$BUILD/tests/usb/$b" ] || { echo "usb vm: $BUILD/tests/usb/$b is not built" >&2; exit 1; }
done

bash "$SRC/tests/vm/setup.sh" --cache "$CACHE"
APPEND=""
[ "$SPEED" = super ] && APPEND="dummy_hcd.is_super_speed=Y"
mkdir -p "$OUT"
rm -f "$OUT/usb_throughput.txt"
set +e
bash "$SRC/tests/vm/run.sh" --cache "$CACHE" --out "$OUT" --groups usb ${APPEND:+--append "$APPEND"} \
  --env DCUSB_SPEED="$SPEED" --env DCUSB_BENCH_MIB="$BENCH_MIB" --timeout 840 \
  -- sh "$SRC/tests/usb/in_vm.sh" "$BUILD" "$@"
RC=$?
set -e
[ -f "$OUT/usb_throughput.txt" ] && { echo "--- $OUT/usb_throughput.txt"; cat "$OUT/usb_throughput.txt"; }
exit $RC

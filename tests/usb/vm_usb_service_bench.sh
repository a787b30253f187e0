#!/bin/sh
# The USB service benchmark inside the VM (docs/BENCHMARKS.md, "USB transport"):
# makes the gadget with depthcue-usb-gadget.sh, runs depthcue_usb_service_bench
# (ControlServer + host SDK, over TCP loopback then over USB) and tears it down.
# Usage (through tests/usb/in_vm.sh run): vm_usb_service_bench.sh BENCH [BENCH_ARGS...]
BENCH=$1; shift
[ -x "$BENCH" ] || { echo "usb-bench: usage: $0 BENCH [ARGS...]"; exit 2; }
HERE=$(cd "$(dirname "$0")" && pwd)
GADGET_SH="$HERE/../../device/usb/depthcue-usb-gadget.sh"
sh "$GADGET_SH" setup --serial SET-BY-THE-SCRIPT || { echo "usb-bench: gadget setup failed"; exit 1; }
"$BENCH" --out "${DCVM_OUT:-/tmp}/usb_service_bench.txt" "$@"; rc=$?
sh "$GADGET_SH" teardown || echo "usb-bench: gadget teardown failed"
exit $rc

#!/bin/sh
# Runs INSIDE the VM (tests/vm/run.sh, module group usb), chrooted into the
# host's / (read-only): starts udevd (libusb sees devices that appear after it
# started, and reports hotplug, only through udev), then runs the program.
# Usage: in_vm.sh gtest TEST_PROGRAM [GTEST_ARGS...]   (depthcue_usb_probe beside it)
#        in_vm.sh run PROGRAM [ARGS...]
set -u
MODE="$1"; shift
[ -n "${DCVM_UDEVADM:-}" ] && [ -x "$DCVM_UDEVADM" ] || { echo "in_vm: no udevadm from the harness (DCVM_UDEVADM)"; exit 1; }
# udevadm runs as the daemon when called systemd-udevd (no rules are needed).
cp "$DCVM_UDEVADM" /run/systemd-udevd
/run/systemd-udevd --daemon --resolve-names=never || { echo "in_vm: systemd-udevd did not start"; exit 1; }
i=0; while [ ! -S /run/udev/control ] && [ $i -lt 100 ]; do sleep 0.05; i=$((i + 1)); done
[ -S /run/udev/control ] || { echo "in_vm: udevd has no control socket"; exit 1; }
echo "in_vm: udevd up, UDC: $(ls /sys/class/udc), speed ${DCUSB_SPEED:-high}"
case "$MODE" in
  gtest)
    TESTS="$1"; shift
    rm -f "$DCVM_OUT/usb_throughput.txt"
    "$TESTS" --gtest_color=no --gtest_output="xml:$DCVM_OUT/usb_vm_tests.xml" "$@" ;;
  run) "$@" ;;
  *) echo "in_vm: mode must be gtest or run"; exit 2 ;;
esac
RC=$?
echo "in_vm: $MODE exited $RC"
exit $RC

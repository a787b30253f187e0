#!/bin/sh
# End to end over USB inside the VM (CTest vm.depthcued_usb; tests/usb/in_vm.sh
# starts udevd first): the gadget made by depthcue-usb-gadget.sh, depthcued
# --listen usb with the synthetic camera, and on the host side depthcue-ctl and the
# host SDK (depthcue_usb_sdk_client) over usb:// addresses:
#   handshake and identity, configure (set / get), discover --usb, stream enhanced
#   frames, a second host process refused while one holds the device and served
#   after, unplug and replug mid-stream with the SDK resuming by itself (and its
#   USB discovery and hotplug watcher), snapshot, stats; then the same
#   depthcue-ctl commands over TCP give the same answers (info, get, set). USB
#   needs credentials as any listener but loopback does: without them a set is
#   refused naming the role; an installer's credentials (DEPTHCUE_CREDENTIALS,
#   provisioned by depthcue-ctl) are used for the rest.
# Usage: vm_depthcued_usb.sh DEPTHCUED DEPTHCUE_CTL SDK_CLIENT
DAEMON=$1 CTL=$2 CLIENT=$3
[ -x "$DAEMON" ] && [ -x "$CTL" ] && [ -x "$CLIENT" ] || { echo "e2e: usage: $0 DEPTHCUED DEPTHCUE_CTL SDK_CLIENT"; exit 2; }
HERE=$(cd "$(dirname "$0")" && pwd)
GADGET_SH="$HERE/../../device/usb/depthcue-usb-gadget.sh"
T="${TMPDIR:-/tmp}/usb-e2e"  # the harness moves scratch space to /run when the tree lives in /tmp
mkdir -p "$T" || { echo "e2e: FAILED: cannot create the scratch folder $T"; exit 1; }
SERIAL=DCUSB-E2E-1
USB="usb://serial/$SERIAL"
FFS=/dev/usb-ffs/depthcue
G=/sys/kernel/config/usb_gadget/depthcue
# The service runs the CPU pipeline on every frame, under emulation, where it is
# some 50-80 times slower than on the host: small frames at 5 fps and one thread
# (OMP_NUM_THREADS), so that it leaves the guest's second CPU to depthcue-ctl and the
# SDK client, whose every start (some 210 libraries to load) takes seconds there.
SIZE=96x64
DPID=""
up() { cut -d' ' -f1 /proc/uptime; }
say() { echo "e2e: [$(up)s] $*"; }
fail() {
  echo "e2e: FAILED: $*"
  [ -n "$DPID" ] && kill "$DPID" 2>/dev/null
  echo "---- depthcued log (last 40 lines)"; tail -40 "$T/daemon.log" 2>/dev/null
  exit 1
}
wait_for() {  # wait_for SECONDS DESCRIPTION COMMAND...
  n=$(($1 * 10)) what=$2; shift 2
  while [ $n -gt 0 ]; do "$@" >/dev/null 2>&1 && return 0; sleep 0.1; n=$((n - 1)); done
  fail "$what"
}
start_daemon() {  # start_daemon LISTEN
  rm -f "$T/daemon.json"
  OMP_NUM_THREADS=1 "$DAEMON" --source synthetic --size $SIZE --fps 5 --backend cpu --no-config --discovery-port off \
    --serial $SERIAL --listen "$1" --ready-file "$T/daemon.json" --credentials-file "$T/credentials" \
    >> "$T/daemon.log" 2>&1 &
  DPID=$!
  wait_for 120 "depthcued did not start listening on $1" test -s "$T/daemon.json"
}
stop_daemon() {
  kill "$DPID"; wait "$DPID"; rc=$?; DPID=""
  [ $rc = 0 ] || fail "depthcued exited $rc after SIGTERM"
}
ctl() { "$CTL" --timeout-ms 20000 "$@"; }

rm -f "$T/credentials" "$T/installer.cred"
"$CTL" credentials create --role installer --out "$T/installer.cred" --store "$T/credentials" ||
  fail "depthcue-ctl credentials create"
sh "$GADGET_SH" setup --serial SET-BY-THE-SCRIPT || fail "gadget setup"
start_daemon "usb:$FFS"
say "depthcued listening: $(cat "$T/daemon.json")"
wait_for 30 "the gadget was not bound" sh -c "[ -n \"\$(cat $G/UDC)\" ]"
UDC=$(cat $G/UDC)
say "gadget bound to $UDC, serial $(cat $G/strings/0x409/serialnumber)"

# Without credentials a connection over USB may do nothing, and nothing changes.
wait_for 30 "depthcue-ctl over $USB" sh -c "\"$CTL\" --device $USB info 2>&1 | grep -q 'needs role viewer'"
ctl --device "$USB" focus 3 > "$T/noauth.out" 2>&1; rc=$?
[ $rc = 4 ] || fail "depthcue-ctl focus 3 without credentials over USB exited $rc, expected 4: $(cat "$T/noauth.out")"
grep -q "set_config needs role installer" "$T/noauth.out" || fail "the refusal does not name the role: $(cat "$T/noauth.out")"
export DEPTHCUE_CREDENTIALS="$T/installer.cred"
say "USB without credentials refused, naming the role; the installer's credentials from here on"

# Handshake, identity, configuration through depthcue-ctl over USB.
wait_for 30 "depthcue-ctl info over $USB" ctl --device "$USB" info
ctl --device "$USB" --json info > "$T/info.usb.json" || fail "depthcue-ctl --json info"
grep -q "\"$SERIAL\"" "$T/info.usb.json" || fail "the identity over USB is not serial $SERIAL: $(cat "$T/info.usb.json")"
ctl --device usb://1209:0001 set focus.distance_m=3 dof.enabled=on || fail "depthcue-ctl set over usb://1209:0001"
[ "$(ctl --device "$USB" get focus.distance_m)" = 3 ] || fail "focus.distance_m is not 3 after set: $(ctl --device "$USB" get focus.distance_m)"
ctl --device "$USB" --json get > "$T/config.usb.json" || fail "depthcue-ctl --json get"
ctl --device "$USB" set dof.aperture_mm=9 > "$T/set.usb.txt" || fail "depthcue-ctl set over USB"
ctl --device "$USB" get > "$T/get.usb.txt" || fail "depthcue-ctl get over USB"
say "configured over USB"
ctl discover --usb > "$T/discover.txt" || fail "depthcue-ctl discover --usb"
cat "$T/discover.txt"
grep -q "^$USB " "$T/discover.txt" || fail "depthcue-ctl discover --usb does not list $USB"

# Frames through the host SDK (its rate lines also go to e2e_usb.txt in the run folder).
RATES="${DCVM_OUT:-$T}/e2e_usb.txt"
: > "$RATES"
"$CLIENT" "$USB" stream 10 $SIZE > "$T/stream.out" 2>&1; rc=$?
cat "$T/stream.out"; grep "frames/s" "$T/stream.out" >> "$RATES"
[ $rc = 0 ] || fail "enhanced frames through the host SDK over USB"

# A second host process while one holds the device: refused, then served.
rm -f "$T/hold.ready"
"$CLIENT" "$USB" hold 20 "$T/hold.ready" > "$T/hold.log" 2>&1 &
HPID=$!
wait_for 30 "the first host process did not connect" test -f "$T/hold.ready"
ctl --device "$USB" info > "$T/second.out" 2>&1; rc=$?
cat "$T/second.out"
[ $rc = 3 ] || fail "a second host process: depthcue-ctl exited $rc, expected 3 (unreachable)"
grep -q "in use by another host process" "$T/second.out" || fail "the refusal does not say the device is in use"
kill "$HPID" 2>/dev/null; wait "$HPID" 2>/dev/null
ctl --device "$USB" info > /dev/null || fail "depthcue-ctl after the first host process left"
say "second host process refused while the first held the device, served after"

# Unplug and replug mid-stream: the SDK resumes by itself.
"$CLIENT" "$USB" resume 5 "$G" "$UDC" > "$T/resume.out" 2>&1; rc=$?
cat "$T/resume.out"; grep "frames/s" "$T/resume.out" >> "$RATES"
[ $rc = 0 ] || fail "the SDK did not resume after unplug and replug"
ctl --device "$USB" snapshot "$T/snap.ppm" || fail "depthcue-ctl snapshot over USB"
test -s "$T/snap.ppm" || fail "the snapshot file is empty"
ctl --device "$USB" stats || fail "depthcue-ctl stats over USB"
stop_daemon
say "depthcued stopped cleanly"

# The same over TCP: the same answers.
start_daemon tcp://127.0.0.1:7610
TCP=tcp://127.0.0.1:7610
ctl --device $TCP set focus.distance_m=3 dof.enabled=on || fail "depthcue-ctl set over TCP"
ctl --device $TCP --json get > "$T/config.tcp.json" || fail "depthcue-ctl --json get over TCP"
ctl --device $TCP set dof.aperture_mm=9 > "$T/set.tcp.txt" || fail "depthcue-ctl set over TCP"
ctl --device $TCP get > "$T/get.tcp.txt" || fail "depthcue-ctl get over TCP"
ctl --device $TCP --json info > "$T/info.tcp.json" || fail "depthcue-ctl --json info over TCP"
stop_daemon
cmp -s "$T/config.usb.json" "$T/config.tcp.json" || fail "the configuration differs over USB and TCP:
$(cat "$T/config.usb.json")
$(cat "$T/config.tcp.json")"
for f in set get; do
  cmp -s "$T/$f.usb.txt" "$T/$f.tcp.txt" || fail "depthcue-ctl $f prints differently over USB and TCP:
$(cat "$T/$f.usb.txt")
---
$(cat "$T/$f.tcp.txt")"
done
# The identity and capabilities are the same; only volatile fields may differ.
python3 - "$T/info.usb.json" "$T/info.tcp.json" <<'EOF' || fail "depthcue-ctl info differs over USB and TCP"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
def strip(j):
    if isinstance(j, dict):
        return {k: strip(v) for k, v in j.items() if not any(w in k for w in ("uptime", "time", "_s", "peer", "uri", "address"))}
    if isinstance(j, list):
        return [strip(v) for v in j]
    return j
if strip(a) != strip(b):
    print("USB:", json.dumps(strip(a), sort_keys=True)); print("TCP:", json.dumps(strip(b), sort_keys=True)); sys.exit(1)
EOF
say "depthcue-ctl gives the same configuration, identity and set/get output over USB and TCP"
# setup --owner on the FunctionFS mounted above without one (root's ep0) mounts it
# again for that user, once the gadget is unbound; a second run leaves it alone.
[ "$(stat -c %u "$FFS/ep0")" = 0 ] || fail "ep0 is not root's before setup --owner: $(stat -c %u "$FFS/ep0")"
sh "$GADGET_SH" unbind || fail "gadget unbind"
sh "$GADGET_SH" setup --owner nobody > "$T/owner.out" 2>&1 || fail "setup --owner nobody: $(cat "$T/owner.out")"
grep -q "mounted again" "$T/owner.out" || fail "setup --owner nobody did not mount FunctionFS again: $(cat "$T/owner.out")"
[ "$(stat -c %u "$FFS/ep0")" = "$(id -u nobody)" ] || fail "ep0 is owned by $(stat -c %u "$FFS/ep0") after setup --owner nobody, not $(id -u nobody)"
sh "$GADGET_SH" setup --owner nobody > "$T/owner2.out" 2>&1 || fail "setup --owner nobody again: $(cat "$T/owner2.out")"
! grep -q "mounted again" "$T/owner2.out" || fail "a second setup --owner nobody mounted FunctionFS again"
say "setup --owner mounts a FunctionFS owned by someone else again, for the owner"
sh "$GADGET_SH" teardown || fail "gadget teardown"
say "OK"

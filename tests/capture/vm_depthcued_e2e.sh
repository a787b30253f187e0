#!/bin/sh
# End to end inside the VM (CTest vm.depthcued_v4l2, run by tests/vm/run.sh):
#   depthcue_v4l2_feed feeds the Middlebury cones pair to /dev/video10 + /dev/video11
#   (v4l2loopback); depthcued --source v4l2:/dev/video10,/dev/video11 captures it;
#   depthcue_v4l2_e2e_client (the host SDK) takes a raw snapshot (checked to be exactly
#   the fed left view) and an enhanced one; the feeder stops (camera lost: the service
#   says so) and starts again (camera back, same settings, exact frames again). At each
#   step the client checks the V4L2 capture counters in the service's statistics
#   (per node, pairing, camera lost/back events; never going down).
# Usage: vm_depthcued_e2e.sh FEED DEPTHCUED CLIENT
FEED=$1 DAEMON=$2 CLIENTBIN=$3
[ -x "$FEED" ] && [ -x "$DAEMON" ] && [ -x "$CLIENTBIN" ] || { echo "e2e: usage: $0 FEED DEPTHCUED CLIENT"; exit 2; }
OUT=${DCVM_OUT:-/tmp}
T="${TMPDIR:-/tmp}/e2e"
mkdir -p "$T"
PORT=7600
# Small views and one thread (OMP_NUM_THREADS): the service runs the CPU pipeline on
# every frame, under emulation (some 50-80 times slower than on the host), and must
# leave the guest's second CPU to the feeder and the client.
SIZE=96x80
CLIENT="$CLIENTBIN tcp://127.0.0.1:$PORT"
FPID="" DPID=""
up() { cut -d' ' -f1 /proc/uptime; }
say() { echo "e2e: [$(up)s] $*"; }
fail() {
  echo "e2e: FAILED: $*"
  [ -n "$DPID" ] && kill "$DPID" 2>/dev/null
  [ -n "$FPID" ] && kill "$FPID" 2>/dev/null
  echo "---- depthcued log (last 30 lines)"; tail -30 "$T/daemon.log" 2>/dev/null
  echo "---- feeder log"; cat "$T/feed.log" 2>/dev/null
  exit 1
}
wait_for() {  # wait_for SECONDS DESCRIPTION COMMAND...
  n=$(($1 * 10)) what=$2; shift 2
  while [ $n -gt 0 ]; do "$@" >/dev/null 2>&1 && return 0; sleep 0.1; n=$((n - 1)); done
  fail "$what"
}
start_feed() {
  rm -f "$T/feed.ready"
  "$FEED" --size $SIZE --fps 10 --ready "$T/feed.ready" /dev/video10 /dev/video11 >> "$T/feed.log" 2>&1 &
  FPID=$!
  wait_for 10 "the feeder did not start" test -f "$T/feed.ready"
}

start_feed
say "feeder running"
OMP_NUM_THREADS=1 "$DAEMON" --source v4l2:/dev/video10,/dev/video11,format=grey,width=${SIZE%x*},height=${SIZE#*x},fps=10,tolerance_ms=20,loss_ms=1500 \
  --listen tcp://127.0.0.1:$PORT --no-config --discovery-port off --backend cpu \
  --ready-file "$T/daemon.json" > "$T/daemon.log" 2>&1 &
DPID=$!
wait_for 90 "depthcued did not start listening" test -s "$T/daemon.json"
say "depthcued listening"

$CLIENT raw $SIZE || fail "raw frame through the host SDK"
$CLIENT enhanced $SIZE || fail "enhanced frame through the host SDK"
$CLIENT counters "$T/counters" 0 0 || fail "capture counters while streaming"

kill "$FPID"; wait "$FPID"; FPID=""
say "feeder stopped (camera gone)"
$CLIENT wait lost 30 || fail "depthcued did not report the camera lost"
$CLIENT counters "$T/counters" 1 0 || fail "capture counters while the camera is lost"
start_feed
say "feeder running again"
$CLIENT wait connected 60 || fail "depthcued did not pick the camera up again"
$CLIENT raw $SIZE || fail "raw frame after the camera came back"
$CLIENT counters "$T/counters" 1 1 || fail "capture counters after the camera came back"
grep -E "camera (lost|back)" "$T/daemon.log"
kill "$DPID"; wait "$DPID"; DPID=""
kill "$FPID"; wait "$FPID"
say "OK"

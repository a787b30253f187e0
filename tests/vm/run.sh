#!/usr/bin/env bash
# depthcue VM test harness, runner.
#
# Boots Debian's kernel (prepared by tests/vm/setup.sh) in qemu-system-x86_64 under
# software emulation, shares this machine's / read-only over 9p, loads the requested
# module groups (in the order of setup.sh), chroots into the shared / and runs COMMAND
# there: the project's own binaries, unchanged. Returns COMMAND's exit code; prints its
# output (OUT/test.log) and, on failure, the step of the VM's /init that failed and the
# tail of the kernel log.
#
# Usage: tests/vm/run.sh --cache DIR --out DIR [options] -- COMMAND [ARGS...]
#   --cache DIR       the set-up step's cache (holds current.env)
#   --out DIR         result folder (created; cleared of an earlier run's results);
#                     writable inside the VM at the same path
#   --groups LIST     module groups, comma separated: v4l2 (vivid, v4l2loopback), usb
#                     (default: v4l2)
#   --append ARGS     extra kernel command line, e.g. module parameters
#                     "vivid.n_devs=2 v4l2loopback.devices=3"
#   --env NAME=VALUE  an environment variable for COMMAND (repeatable)
#   --timeout S       wall-clock limit of the whole VM run (default 300)
#   --memory MB       guest memory (default 1024)     --smp N   guest CPUs (default 2)
# Inside the VM COMMAND sees: the host's / read-only, tmpfs /tmp and /run, /dev with the
# VM's devices, the result folder writable, DCVM_MODULES (the kernel's unpacked
# /lib/modules/<version>), DCVM_V4L2LOOPBACK, DCVM_UDEVADM, DCVM_OUT, DCVM=1.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
CACHE="" OUT="" GROUPS_="v4l2" APPEND="" TIMEOUT=300 MEM=1024 SMP=2
ENVS=()
usage() { sed -n '2,24p' "$0"; }
while [ $# -gt 0 ]; do
  case "$1" in
    --cache) CACHE="$2"; shift 2 ;;
    --out) OUT="$2"; shift 2 ;;
    --groups) GROUPS_="$2"; shift 2 ;;
    --append) APPEND="$APPEND $2"; shift 2 ;;
    --env) ENVS+=("$2"); shift 2 ;;
    --timeout) TIMEOUT="$2"; shift 2 ;;
    --memory) MEM="$2"; shift 2 ;;
    --smp) SMP="$2"; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    --) shift; break ;;
    *) echo "vm run: unknown argument '$1'" >&2; usage >&2; exit 2 ;;
  esac
done
[ -n "$CACHE" ] && [ -n "$OUT" ] && [ $# -gt 0 ] || { usage >&2; exit 2; }

fail() { echo "vm run: step '$1' failed: $2" >&2; exit 1; }

[ -f "$CACHE/current.env" ] || fail setup "$CACHE/current.env is missing: run tests/vm/setup.sh --cache $CACHE (CTest: the vm.setup test)"
# shellcheck disable=SC1091
. "$CACHE/current.env"
for f in "$DCVM_VMLINUZ" "$DCVM_INITRAMFS"; do
  [ -f "$f" ] || fail setup "$f is missing: run tests/vm/setup.sh --cache $CACHE again"
done
command -v qemu-system-x86_64 >/dev/null || fail qemu "qemu-system-x86_64 not found: run tools/setup.sh"

mkdir -p "$OUT"
OUT="$(cd "$OUT" && pwd)"
case "$OUT" in *[[:space:]]*) fail args "the result folder '$OUT' must not contain spaces (it goes on the kernel command line)" ;; esac
rm -f "$OUT/rc" "$OUT/failed" "$OUT/test.log" "$OUT/console.log" "$OUT/dmesg.log" "$OUT/cmd.sh"

# A tree (build, cache, results, the command) under the host's /tmp must stay visible in
# the VM: then /init leaves /tmp alone and scratch space moves to /run (a tmpfs).
KEEPTMP=0
for p in "$PWD" "$OUT" "$CACHE" "${1:-}"; do
  case "$p" in /tmp|/tmp/*) KEEPTMP=1 ;; esac
done
SCRATCH=/tmp
[ "$KEEPTMP" = 1 ] && SCRATCH=/run/dcvm-tmp

# COMMAND goes into a script so that no quoting survives the kernel command line.
q() { printf "'%s'" "$(printf '%s' "$1" | sed "s/'/'\\\\''/g")"; }
{
  echo "#!/bin/sh"
  echo "# written by tests/vm/run.sh; run by the VM's /init inside the chroot"
  echo "mkdir -p $SCRATCH"
  echo "export PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin HOME=$SCRATCH TMPDIR=$SCRATCH LANG=C.UTF-8"
  echo "export DCVM=1 DCVM_OUT=$(q "$OUT") DCVM_MODULES=$(q "$DCVM_MODULES")"
  echo "export DCVM_V4L2LOOPBACK=$(q "$DCVM_V4L2LOOPBACK") DCVM_UDEVADM=$(q "${DCVM_UDEVADM:-}")"
  for e in ${ENVS[@]+"${ENVS[@]}"}; do echo "export ${e%%=*}=$(q "${e#*=}")"; done
  printf 'cd %s || exit 125\n' "$(q "$PWD")"
  printf 'exec'; for a in "$@"; do printf ' %s' "$(q "$a")"; done; echo
} > "$OUT/cmd.sh"

T0=$(date +%s.%N)
set +e
timeout -k 10 "$TIMEOUT" qemu-system-x86_64 -accel tcg -cpu qemu64 -m "$MEM" -smp "$SMP" \
  -kernel "$DCVM_VMLINUZ" -initrd "$DCVM_INITRAMFS" \
  -append "console=ttyS0 panic=-1 loglevel=4 dcvm.out=$OUT dcvm.groups=$GROUPS_ dcvm.keeptmp=$KEEPTMP $APPEND" \
  -virtfs local,path=/,mount_tag=hostroot,security_model=none,readonly=on,multidevs=remap \
  -virtfs local,path="$OUT",mount_tag=dcvmout,security_model=none,multidevs=remap \
  -nographic -no-reboot -nodefaults -serial stdio < /dev/null > "$OUT/console.log" 2>&1
QRC=$?
set -e
WALL=$(awk "BEGIN{printf \"%.1f\", $(date +%s.%N) - $T0}")
BOOT=$(sed -n 's/^dcvm: step run at \([0-9.]*\)s.*/\1/p' "$OUT/console.log" | tail -1)

[ -f "$OUT/test.log" ] && cat "$OUT/test.log"
last_step=$(sed -n 's/^dcvm: step \([^ ]*\).*/\1/p' "$OUT/console.log" | tail -1)
if [ -f "$OUT/rc" ]; then
  RC=$(cat "$OUT/rc")
  echo "vm run: command exited $RC; VM wall time ${WALL} s (qemu start to poweroff), /init reached the command at ${BOOT:-?} s of guest uptime"
  if [ "$RC" != 0 ]; then
    echo "vm run: step 'command' failed: $* exited $RC (log above; console: $OUT/console.log, kernel log: $OUT/dmesg.log)" >&2
  fi
  exit "$RC"
fi
echo "---- VM console (last 40 lines of $OUT/console.log) ----" >&2
tail -40 "$OUT/console.log" >&2
if [ "$QRC" = 124 ] || [ "$QRC" = 137 ]; then
  fail "${last_step:-boot}" "the VM ran past --timeout ${TIMEOUT} s (last /init step: ${last_step:-none, the kernel did not reach /init})"
fi
if grep -q '^dcvm: FAILED step' "$OUT/console.log"; then
  fail "${last_step:-boot}" "$(sed -n 's/^dcvm: FAILED step [^:]*: //p' "$OUT/console.log" | tail -1)"
fi
fail "${last_step:-boot}" "qemu exited $QRC without a result (last /init step: ${last_step:-none, the kernel did not reach /init})"

#!/usr/bin/env bash
# The Debian packages in a clean root (docs/PACKAGING.md, "The clean-root test"):
# mmdebstrap makes a minimal bookworm root from Debian's mirror (nothing cached),
# and apt inside it installs every .deb of DEB_DIR with its dependencies. Then, in
# that root: the system user and its state folder exist, the units verify
# (systemd-analyze verify --root), depthcued started by the unit's own ExecStart=
# and User= (no systemd runs in a chroot) is reached with depthcue-ctl, a setting
# is saved; depthcue-device is removed (the saved configuration and the edited
# /etc/default/depthcued stay), reinstalled (the setting is back), purged (both
# gone); the other packages are purged too.
#   tests/deb/clean_root_test.sh DEB_DIR [SUITE]      (SUITE: default bookworm)
# Needs root (or user namespaces: mmdebstrap's unshare mode) and the network.
# Exit status: 0 every check passed, 1 a check failed (the step says which), 2 usage.
set -euo pipefail

if [ "${1:-}" = --in-root ]; then
  # The customize hook: mmdebstrap runs it with the root's path, the root's /proc,
  # /dev and /sys mounted.
  ROOT=$2
  t0=${3:-$(date +%s%N)}  # the test's start: the times below include mmdebstrap's
  step() {
    local ds=$((($(date +%s%N) - t0) / 100000000))
    printf 'clean-root: [%4d.%d s] %s\n' $((ds / 10)) $((ds % 10)) "$*"
  }
  fail() { echo "clean-root: FAILED: $*" >&2; exit 1; }
  in_root() { chroot "$ROOT" "$@"; }
  # A failed check must not leave depthcued running in the root (mmdebstrap could
  # then not unmount its /proc and /dev): whatever ends this hook kills it.
  pid=""
  kill_daemon() {
    if [ -n "$pid" ] && kill -0 "$pid" 2> /dev/null; then kill -KILL "$pid" 2> /dev/null || true; fi
    jobs -p | xargs -r kill -KILL 2> /dev/null || true
    wait 2> /dev/null || true
  }
  trap kill_daemon EXIT
  unit=$(in_root sh -c 'ls /usr/lib/systemd/system/depthcued.service /lib/systemd/system/depthcued.service 2>/dev/null | head -1')
  [ -n "$unit" ] || fail "no depthcued.service installed"

  step "installed: $(in_root dpkg-query -W -f='${Package} ${Version}\n' 'depthcue*' 'libdepthcue*' 'python3-depthcue' 'gstreamer1.0-depthcue' 2>/dev/null | tr '\n' ';')"
  # The system user, its state folder (0700, its own), the conffile.
  in_root getent passwd depthcue > /dev/null || fail "no system user depthcue"
  [ "$(in_root stat -c '%U:%G %a' /var/lib/depthcue)" = "depthcue:depthcue 700" ] \
    || fail "/var/lib/depthcue is $(in_root stat -c '%U:%G %a' /var/lib/depthcue), not depthcue:depthcue 700"
  in_root id -nG depthcue | grep -qw video || fail "depthcue is not in the group video"
  grep -q '^/etc/default/depthcued$' "$ROOT/var/lib/dpkg/info/depthcue-device.conffiles" \
    || fail "/etc/default/depthcued is not a conffile"
  step "user depthcue, /var/lib/depthcue depthcue:depthcue 700, conffile /etc/default/depthcued"
  if command -v systemd-analyze > /dev/null; then
    # Checks the installed units against the installed tree (ExecStart= binaries, users).
    # The root has no systemd, so the targets the units order against (sysinit.target
    # and the like, systemd's own) are not found there: only that is left out.
    systemd-analyze verify --root="$ROOT" "$unit" "$(dirname "$unit")/depthcue-usb-gadget.service" > "$ROOT/tmp/verify.txt" 2>&1 || true
    grep -v -E '^[a-z.-]+\.service: Failed to create [a-z.-]+\.service/start: Unit [a-z.-]+\.target not found\.$' \
      "$ROOT/tmp/verify.txt" > "$ROOT/tmp/verify-findings.txt" || true
    if [ -s "$ROOT/tmp/verify-findings.txt" ]; then cat "$ROOT/tmp/verify-findings.txt"; fail "systemd-analyze verify found the above"; fi
    step "systemd-analyze verify --root: no finding (but the targets of systemd, which the root lacks)"
  else
    step "NOTE: no systemd-analyze on this machine: the units are not verified"
  fi
  for p in depthcued depthcue-ctl depthcue-render depthcue-eval; do
    v=$(in_root "$p" --version 2>&1 | head -1) || fail "$p --version: $v"
    echo "  $p --version: $v"
  done
  in_root python3 -c 'import depthcue; print("  python3: import depthcue from", depthcue.__file__)' \
    || fail "python3 cannot import depthcue"
  in_root gst-inspect-1.0 depthcuesrc > /dev/null 2>&1 && echo "  gst-inspect-1.0 depthcuesrc: found" \
    || echo "  gst-inspect-1.0: not installed in the root (gstreamer1.0-tools is no dependency): not checked"

  # The operator's edit of the conffile: the test pattern on a free loopback port,
  # a ready file to find it (kept across remove and reinstall, as dpkg keeps an
  # edited conffile).
  sed -i 's|^DEPTHCUED_OPTS=.*|DEPTHCUED_OPTS="--source test-pattern --size 160x120 --fps 10 --backend cpu --listen tcp://127.0.0.1:0 --discovery-port off --ready-file /var/lib/depthcue/ready.json"|' \
    "$ROOT/etc/default/depthcued"
  exec_start=$(sed -n 's/^ExecStart=//p' "$ROOT$unit")
  user=$(sed -n 's/^User=//p' "$ROOT$unit")
  echo "  the unit: User=$user ExecStart=$exec_start"
  start_daemon() {
    rm -f "$ROOT/var/lib/depthcue/ready.json"
    # As systemd would: the unit's user, its EnvironmentFile, its ExecStart line
    # ($DEPTHCUED_OPTS split on white space, as systemd splits an unquoted $VAR).
    chroot "$ROOT" runuser -u "$user" -- sh -c ". /etc/default/depthcued && exec $exec_start" \
      > "$ROOT/tmp/depthcued.log" 2>&1 &
    for _ in $(seq 1 300); do
      [ -s "$ROOT/var/lib/depthcue/ready.json" ] && break
      kill -0 $! 2> /dev/null || { cat "$ROOT/tmp/depthcued.log"; fail "depthcued exited at its start"; }
      sleep 0.1
    done
    [ -s "$ROOT/var/lib/depthcue/ready.json" ] || { cat "$ROOT/tmp/depthcued.log"; fail "depthcued wrote no ready file in 30 s"; }
    uri=$(sed -n 's/.*"control_uri": "\([^"]*\)".*/\1/p' "$ROOT/var/lib/depthcue/ready.json")
    pid=$(sed -n 's/.*"pid": \([0-9]*\).*/\1/p' "$ROOT/var/lib/depthcue/ready.json")
    # By number: this machine's /etc/passwd is not the root's.
    [ "$(stat -c %u "/proc/$pid")" = "$(in_root id -u "$user")" ] \
      || fail "depthcued runs as uid $(stat -c %u "/proc/$pid"), not $user's ($(in_root id -u "$user"))"
  }
  stop_daemon() {
    kill -TERM "$pid"
    for _ in $(seq 1 150); do kill -0 "$pid" 2> /dev/null || break; sleep 0.1; done
    if kill -0 "$pid" 2> /dev/null; then kill -KILL "$pid"; fail "depthcued did not stop on SIGTERM"; fi
    wait || true
  }
  ctl() { in_root depthcue-ctl --device "$uri" "$@"; }

  start_daemon
  step "depthcued runs as $user (pid $pid) at $uri"
  ctl info > "$ROOT/tmp/info.txt"
  sed 's/^/  /' "$ROOT/tmp/info.txt" | head -5
  ctl set focus.distance_m=3.5 > /dev/null || fail "depthcue-ctl set"
  ctl save > /dev/null || fail "depthcue-ctl save"
  [ "$(in_root stat -c %U /var/lib/depthcue/config.json)" = depthcue ] || fail "config.json is not the service user's"
  stop_daemon
  step "depthcue-ctl set focus.distance_m=3.5, save: /var/lib/depthcue/config.json written; stopped"

  in_root apt-get remove -y -qq depthcue-device > /dev/null
  [ ! -e "$ROOT/usr/bin/depthcued" ] || fail "depthcued is still there after remove"
  [ -f "$ROOT/var/lib/depthcue/config.json" ] || fail "remove deleted the saved configuration"
  grep -q 'test-pattern' "$ROOT/etc/default/depthcued" || fail "remove lost the edited /etc/default/depthcued"
  [ "$(in_root dpkg-query -W -f='${db:Status-Status}' depthcue-device)" = config-files ] || fail "not in state config-files"
  step "removed: the configuration and the edited conffile stay (state config-files)"

  in_root sh -c 'apt-get install -y -qq /tmp/debs/depthcue-device_*.deb' > /dev/null
  start_daemon
  got=$(ctl get focus.distance_m)
  stop_daemon
  echo "  depthcue-ctl get focus.distance_m: $got"
  case "$got" in *3.5*) ;; *) fail "the saved focus.distance_m did not survive the reinstall (got '$got')" ;; esac
  step "reinstalled: the saved setting is back"

  in_root apt-get purge -y -qq depthcue-device > /dev/null
  [ ! -e "$ROOT/var/lib/depthcue" ] || fail "purge left /var/lib/depthcue"
  [ ! -e "$ROOT/etc/default/depthcued" ] || fail "purge left /etc/default/depthcued"
  step "purged: /var/lib/depthcue and /etc/default/depthcued are gone"
  # (dpkg-query fails for a pattern nothing matches, as cuda-cudart-* without CUDA.)
  others=$(in_root dpkg-query -W -f='${Package} ${db:Status-Status}\n' 'libdepthcue*' 'depthcue*' 'python3-depthcue' \
             'gstreamer1.0-depthcue' 'cuda-cudart-*' 2>/dev/null | awk '$2 == "installed" { print $1 }' | tr '\n' ' ' || true)
  [ -n "$others" ] || fail "no other package of the project was installed"
  # shellcheck disable=SC2086 # a list of package names
  in_root apt-get purge -y -qq $others > /dev/null
  left=$(in_root dpkg-query -W -f='${Package} ${db:Status-Status}\n' 'libdepthcue*' 'depthcue*' 2>/dev/null | grep -v 'not-installed' || true)
  [ -z "$left" ] || fail "left after purging every package: $left"
  step "every package purged"
  exit 0
fi

DEBS=${1:-}
SUITE=${2:-bookworm}
[ -n "$DEBS" ] && [ -d "$DEBS" ] || { echo "usage: clean_root_test.sh DEB_DIR [SUITE]" >&2; exit 2; }
DEBS=$(cd "$DEBS" && pwd)
ls "$DEBS"/depthcue-device_*.deb > /dev/null || { echo "clean-root: no depthcue-device_*.deb in $DEBS" >&2; exit 2; }
command -v mmdebstrap > /dev/null || { echo "clean-root: mmdebstrap is not installed (tools/setup.sh)" >&2; exit 1; }
t_start=$(date +%s%N)
work=$(mktemp -d /tmp/depthcue-clean-root.XXXXXX)
trap 'rm -rf "$work"' EXIT
cp "$DEBS"/*.deb "$work/"

# A CUDA build's packages depend on NVIDIA's CUDA runtime package
# (cuda-cudart-MAJOR-MINOR), which Debian does not have. Where this machine's CUDA
# toolkit is not a package either (NVIDIA's installer), a stand-in of that package
# is made from its libcudart, with NVIDIA's layout (/usr/local/cuda-M.m/targets/...,
# /etc/ld.so.conf.d): on the device, JetPack's repository has the real one.
for dep in $(for d in "$work"/*.deb; do dpkg-deb -f "$d" Depends; done | tr ',|' '\n\n' | sed 's/(.*//; s/ //g' \
             | grep '^cuda-cudart-[0-9]*-[0-9]*$' | sort -u); do
  mm=${dep#cuda-cudart-}
  major=${mm%-*}
  minor=${mm#*-}
  lib=$(ls /usr/local/cuda-"$major.$minor"/targets/*/lib/libcudart.so."$major"* /usr/local/cuda/lib64/libcudart.so."$major"* \
          2> /dev/null | head -1 || true)
  [ -n "$lib" ] || { echo "clean-root: the packages need $dep, and this machine has no libcudart.so.$major to stand in" >&2; exit 1; }
  triplet=$(dpkg-architecture -qDEB_HOST_GNU_CPU 2>/dev/null || uname -m)-linux
  pkg="$work/standin-$dep"
  libdir="/usr/local/cuda-$major.$minor/targets/$triplet/lib"
  mkdir -p "$pkg/DEBIAN" "$pkg$libdir" "$pkg/etc/ld.so.conf.d"
  cp -L "$lib" "$pkg$libdir/libcudart.so.$major"
  echo "$libdir" > "$pkg/etc/ld.so.conf.d/$dep.conf"
  printf 'Package: %s\nVersion: %s.%s-standin\nArchitecture: %s\nMaintainer: depthcue tests <tests@depthcue.example.org>\nDescription: stand-in for NVIDIA'"'"'s %s (the clean-root test)\n' \
    "$dep" "$major" "$minor" "$(dpkg --print-architecture)" "$dep" > "$pkg/DEBIAN/control"
  printf '#!/bin/sh\nldconfig\n' > "$pkg/DEBIAN/postinst"
  chmod 755 "$pkg/DEBIAN/postinst"
  dpkg-deb --root-owner-group --build "$pkg" "$work/$dep.deb" > /dev/null
  rm -rf "$pkg"
  echo "clean-root: NOTE: $dep is a stand-in made from $lib (Debian has no CUDA runtime package)"
done

echo "clean-root: mmdebstrap $SUITE (variant apt), then apt in it installs $(ls "$work"/*.deb | wc -l) local packages"
# --format=null: the root is thrown away after the hooks. force-unsafe-io: dpkg
# does not fsync every file of a root that is thrown away.
# As root (mmdebstrap's root mode; tools/setup.sh's sudo where CI is not root).
SUDO=""
[ "$(id -u)" = 0 ] || SUDO=sudo
self="$(cd "$(dirname "$0")" && pwd)/$(basename "$0")"
$SUDO mmdebstrap --variant=apt --mode=auto --format=null --dpkgopt=force-unsafe-io \
  --aptopt='Acquire::Languages "none"' --aptopt='Acquire::Retries "3"' \
  --customize-hook="mkdir -p \"\$1/tmp/debs\" && cp \"$work\"/*.deb \"\$1/tmp/debs/\"" \
  --customize-hook="echo \"clean-root: [\$(((\$(date +%s%N) - $t_start) / 1000000000)) s] the root is made; apt installs the packages\"" \
  --customize-hook='chroot "$1" sh -c "apt-get install -y -q --no-install-recommends /tmp/debs/*.deb"' \
  --customize-hook="\"$self\" --in-root \"\$1\" $t_start" \
  "$SUITE" /dev/null
echo "clean-root: passed"

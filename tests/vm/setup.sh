#!/usr/bin/env bash
# depthcue VM test harness, set-up step.
#
# Prepares everything the runner (tests/vm/run.sh) needs to boot Debian's own kernel
# under qemu's software emulation (TCG) with real V4L2 drivers (vivid, v4l2loopback)
# and the USB gadget stack, WITHOUT installing any kernel on this machine:
#   1. resolve   the kernel package that `linux-image-amd64` depends on (never hard-coded:
#                it changes with Debian point releases)
#   2. download  `apt-get download` of that kernel image, its linux-headers (+ -common,
#                linux-kbuild), udev and v4l2loopback-dkms into CACHE/debs
#   3. unpack    `dpkg -x` of each package under CACHE/<kernel version>/
#   4. build     v4l2loopback from the dkms source against the unpacked headers
#   5. initramfs busybox-static + the modules the VM loads + tests/vm/init
# Each step is skipped when its output is already there for this kernel version and
# this version of the harness (a stamp holds a hash of the harness files).
#
# Usage: tests/vm/setup.sh --cache DIR
# Needs (tools/setup.sh installs them): qemu-system-x86, busybox-static, cpio, kmod,
# gcc-12 + make (build-essential), dpkg, apt.
# On success prints the environment file CACHE/current.env that run.sh reads.
# On failure exits 1 with "vm setup: step '<name>' failed: <why>".
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
CACHE=""
while [ $# -gt 0 ]; do
  case "$1" in
    --cache) CACHE="$2"; shift 2 ;;
    -h|--help) sed -n '2,22p' "$0"; exit 0 ;;
    *) echo "vm setup: unknown argument '$1' (usage: setup.sh --cache DIR)" >&2; exit 2 ;;
  esac
done
[ -n "$CACHE" ] || { echo "vm setup: --cache DIR is required" >&2; exit 2; }
mkdir -p "$CACHE"
CACHE="$(cd "$CACHE" && pwd)"

STEP=""
fail() { echo "vm setup: step '$STEP' failed: $*" >&2; exit 1; }
step() { STEP="$1"; echo "vm setup: [$STEP] $2"; }
T_START=$(date +%s.%N)

# The V4L2 modules in load order (busybox insmod: the .deb has no modules.dep), the
# 9p root share, and the USB gadget stack. init loads them in this order.
MODS_V4L2="mc videodev videobuf2-common videobuf2-v4l2 rc-core cec v4l2-dv-timings v4l2-tpg videobuf2-memops videobuf2-dma-contig videobuf2-vmalloc vivid"
MODS_9P="virtio_ring virtio virtio_pci_legacy_dev virtio_pci_modern_dev virtio_pci netfs fscache 9pnet 9pnet_virtio 9p"
MODS_USB="usb-common usbcore udc-core dummy_hcd configfs libcomposite usb_f_fs"

# ---------------------------------------------------------------------------
step tools "checking the host tools"
case "$(uname -m)" in
  x86_64) ;;
  *) fail "the VM tests boot Debian's amd64 kernel and need an x86_64 host (this is $(uname -m))" ;;
esac
missing=()
for t in qemu-system-x86_64 busybox cpio gzip dpkg dpkg-deb apt-get apt-cache make gcc-12 sha256sum; do
  command -v "$t" >/dev/null 2>&1 || missing+=("$t")
done
[ -x /bin/busybox ] || missing+=("/bin/busybox (busybox-static)")
if [ "${#missing[@]}" -gt 0 ]; then
  fail "missing ${missing[*]}: run tools/setup.sh (packages qemu-system-x86 busybox-static cpio kmod build-essential)"
fi
bb_applets=$(/bin/busybox --list 2>/dev/null || true)
bb_ldd=$(ldd /bin/busybox 2>&1 || true)
if ! grep -qx insmod <<<"$bb_applets" || ! grep -q 'not a dynamic' <<<"$bb_ldd"; then
  fail "/bin/busybox must be the static busybox with insmod (package busybox-static)"
fi

# ---------------------------------------------------------------------------
step resolve "finding the kernel that linux-image-amd64 depends on"
KPKG=$(apt-cache depends linux-image-amd64 2>/dev/null | sed -n 's/.*Depends: \(linux-image-[0-9][^ ]*\).*/\1/p' | head -1)
[ -n "$KPKG" ] || fail "apt-cache depends linux-image-amd64 names no linux-image-<version> package (run apt-get update)"
KVER=${KPKG#linux-image-}
HPKG=linux-headers-$KVER
echo "vm setup: kernel $KVER"

V="$CACHE/$KVER"
mkdir -p "$CACHE/debs" "$V"
STAMP_HASH=$(cat "$HERE/setup.sh" "$HERE/init" | sha256sum | cut -c1-16)
if [ -f "$V/stamp" ] && [ "$(cat "$V/stamp")" = "$STAMP_HASH" ] && [ -f "$CACHE/current.env" ] \
   && grep -q "DCVM_KVER=$KVER\$" "$CACHE/current.env"; then
  echo "vm setup: up to date for $KVER (delete $V to rebuild)"
  exit 0
fi

# ---------------------------------------------------------------------------
step download "apt-get download of the kernel, headers, udev and v4l2loopback-dkms"
# The headers package depends on its -common package and on linux-kbuild-<major.minor>.
deps=$(apt-cache depends "$HPKG" 2>/dev/null | sed -n 's/^ *Depends: \(linux-headers-[^ ]*-common\|linux-kbuild-[^ ]*\)$/\1/p' | sort -u)
[ -n "$deps" ] || fail "apt-cache depends $HPKG names no -common / linux-kbuild package"
PKGS=("$KPKG" "$HPKG" $deps udev v4l2loopback-dkms)
have_deb() { compgen -G "$CACHE/debs/${1}_*.deb" >/dev/null; }
want=()
for p in "${PKGS[@]}"; do have_deb "$p" || want+=("$p"); done
if [ "${#want[@]}" -gt 0 ]; then
  APT_OPTS=(-q)
  # As root, apt drops to the _apt user, which may not write here; download as root then.
  [ "$(id -u)" = 0 ] && APT_OPTS+=(-o APT::Sandbox::User=root)
  if ! (cd "$CACHE/debs" && apt-get download "${APT_OPTS[@]}" "${want[@]}" > "$CACHE/download.log" 2>&1); then
    # Stale package lists name a version the mirror no longer has: refresh once (root only).
    if [ "$(id -u)" = 0 ] && apt-get update -qq > "$CACHE/update.log" 2>&1 \
       && (cd "$CACHE/debs" && apt-get download "${APT_OPTS[@]}" "${want[@]}" > "$CACHE/download.log" 2>&1); then
      :
    else
      tail -5 "$CACHE/download.log" >&2 || true
      fail "apt-get download ${want[*]} (see $CACHE/download.log; is Debian's package registry reachable?)"
    fi
  fi
fi
for p in "${PKGS[@]}"; do have_deb "$p" || fail "$p: no .deb in $CACHE/debs after download"; done
deb_of() { ls "$CACHE/debs/${1}"_*.deb | sort -V | tail -1; }

# ---------------------------------------------------------------------------
step unpack "dpkg -x of the packages under $V"
rm -rf "$V/kernel" "$V/udev" "$V/headers" "$V/v4l2loopback-src"
dpkg -x "$(deb_of "$KPKG")" "$V/kernel" || fail "dpkg -x $KPKG"
dpkg -x "$(deb_of udev)" "$V/udev" || fail "dpkg -x udev"
for p in "$HPKG" $deps; do dpkg -x "$(deb_of "$p")" "$V/headers" || fail "dpkg -x $p"; done
dpkg -x "$(deb_of v4l2loopback-dkms)" "$V/v4l2loopback-src" || fail "dpkg -x v4l2loopback-dkms"
VMLINUZ="$V/kernel/boot/vmlinuz-$KVER"
[ -f "$VMLINUZ" ] || fail "$KPKG has no /boot/vmlinuz-$KVER"
MODROOT="$V/kernel/lib/modules/$KVER"
[ -d "$MODROOT/kernel" ] || fail "$KPKG has no /lib/modules/$KVER/kernel"
KHDR="$V/headers/usr/src/linux-headers-$KVER"
[ -f "$KHDR/Makefile" ] || fail "$HPKG has no /usr/src/linux-headers-$KVER/Makefile"
# The arch headers' Makefile includes the -common tree by its installed (absolute) path;
# point it at the unpacked copy. The scripts/tools links are relative and stay valid.
sed -i "s|^include /usr/src/|include $V/headers/usr/src/|" "$KHDR/Makefile"

# ---------------------------------------------------------------------------
step build-v4l2loopback "building v4l2loopback against linux-headers-$KVER"
LBSRC=$(ls -d "$V"/v4l2loopback-src/usr/src/v4l2loopback-* 2>/dev/null | head -1)
[ -n "$LBSRC" ] || fail "v4l2loopback-dkms has no /usr/src/v4l2loopback-* source"
rm -rf "$V/v4l2loopback"; cp -r "$LBSRC" "$V/v4l2loopback"
if ! make -C "$KHDR" M="$V/v4l2loopback" modules > "$V/v4l2loopback-build.log" 2>&1; then
  tail -20 "$V/v4l2loopback-build.log" >&2
  fail "make of v4l2loopback (log: $V/v4l2loopback-build.log)"
fi
[ -f "$V/v4l2loopback/v4l2loopback.ko" ] || fail "v4l2loopback.ko was not built"

# ---------------------------------------------------------------------------
step initramfs "busybox initramfs with the modules and tests/vm/init"
R="$V/initramfs"
rm -rf "$R"; mkdir -p "$R"/{bin,proc,sys,dev,tmp,run,host,lib/modules}
cp /bin/busybox "$R/bin/busybox"
cp "$HERE/init" "$R/init"; chmod 755 "$R/init"
copy_module() {  # name -> $R/lib/modules/<name>.ko (decompressed where Debian compresses)
  local f
  f=$(find "$MODROOT/kernel" \( -name "$1.ko" -o -name "$1.ko.xz" -o -name "$1.ko.zst" \) | head -1)
  [ -n "$f" ] || fail "module $1 is not in $KPKG"
  case "$f" in
    *.ko) cp "$f" "$R/lib/modules/$1.ko" ;;
    *.xz) xz -dc "$f" > "$R/lib/modules/$1.ko" || fail "xz -d $f" ;;
    *.zst) zstd -qdc "$f" > "$R/lib/modules/$1.ko" || fail "zstd -d $f" ;;
  esac
}
for m in $MODS_V4L2 $MODS_9P $MODS_USB; do copy_module "$m"; done
cp "$V/v4l2loopback/v4l2loopback.ko" "$R/lib/modules/v4l2loopback.ko"
echo "$MODS_9P" > "$R/lib/modules/group.9p"
echo "$MODS_V4L2 v4l2loopback" > "$R/lib/modules/group.v4l2"
echo "$MODS_USB" > "$R/lib/modules/group.usb"
(cd "$R" && find . | cpio -o -H newc --quiet | gzip -1) > "$V/initramfs.gz.tmp" || fail "cpio/gzip of $R"
mv "$V/initramfs.gz.tmp" "$V/initramfs.gz"

# udevadm from the unpacked udev package: copied as "systemd-udevd" it runs as the udev
# daemon, which tests that need hotplug (libusb) start inside the VM.
UDEVADM=""
for c in "$V/udev/bin/udevadm" "$V/udev/usr/bin/udevadm"; do
  [ -f "$c" ] && { UDEVADM="$c"; break; }
done

cat > "$CACHE/current.env.tmp" <<EOF
# Written by tests/vm/setup.sh; read by tests/vm/run.sh.
DCVM_VMLINUZ=$VMLINUZ
DCVM_INITRAMFS=$V/initramfs.gz
DCVM_MODULES=$MODROOT
DCVM_V4L2LOOPBACK=$V/v4l2loopback/v4l2loopback.ko
DCVM_UDEVADM=$UDEVADM
DCVM_KVER=$KVER
EOF
mv "$CACHE/current.env.tmp" "$CACHE/current.env"
echo "$STAMP_HASH" > "$V/stamp"
echo "vm setup: done in $(awk "BEGIN{printf \"%.1f\", $(date +%s.%N) - $T_START}") s; environment in $CACHE/current.env"

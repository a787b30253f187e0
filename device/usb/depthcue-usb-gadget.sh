#!/bin/sh
# depthcue-usb-gadget.sh: sets up the depthcue USB gadget through configfs
# (docs/USB.md, "Device set-up"). Run as root on the device.
#
#   depthcue-usb-gadget.sh setup    [options]   make the gadget and mount its FunctionFS
#   depthcue-usb-gadget.sh bind     [options]   bind it to a UDC (the serving process can do it)
#   depthcue-usb-gadget.sh unbind   [options]   unbind it: the host sees an unplug
#   depthcue-usb-gadget.sh teardown [options]   undo setup (stop the serving process first)
#   depthcue-usb-gadget.sh status   [options]
#   depthcue-usb-gadget.sh --version           the project version
#
# Options (defaults in brackets):
#   --gadget NAME        configfs gadget name                          [depthcue]
#   --function NAME      FunctionFS instance name (functions/ffs.NAME)  [depthcue]
#   --ffs-dir DIR        where the FunctionFS is mounted           [/dev/usb-ffs/NAME]
#   --vid HEX --pid HEX  idVendor, idProduct                  [0x1209, 0x0001: pid.codes
#                        test ids; a product uses its own]
#   --serial TEXT        iSerialNumber [the host name]; a GadgetListener given a serial
#                        writes its own here when it binds the gadget itself
#   --manufacturer TEXT  [depthcue]      --product TEXT  [depthcue stereo camera]
#   --max-power MA       bMaxPower in mA                                       [250]
#   --udc NAME|auto      for bind: which UDC (auto: the first in /sys/class/udc)
#   --owner USER         for setup: the FunctionFS files (ep0, the endpoints) belong to
#                        USER and its group, mode 0600, so that a service running as
#                        USER serves them (depthcue-usb-gadget.service: depthcue)  [root]
#   --if-set-up          for bind and unbind: without the gadget, say so and exit 0
#                        (depthcued.service runs them whether USB is used or not)
#
# setup is idempotent (existing attributes are rewritten). The gadget can only be
# bound once a process has written the function's descriptors to ep0: the process
# serving the function (`depthcued --listen usb`, through depthcue::usb::GadgetListener)
# binds the gadget when ready, or, told udc=none (`--listen usb:DIR?udc=none`),
# leaves it to `bind`.
# A gadget composed with other functions (ACM, RNDIS, ...) works too: add the
# depthcue function to an existing gadget with --gadget NAME.
# Exit status: 0 done, 1 failed (the message names the step), 2 bad usage.
set -eu
# The project version; the build writes it into the copy it installs
# (device/usb/CMakeLists.txt).
VERSION="@PROJECT_VERSION@"

# The comment block at the top of this file, without its "# ".
usage() { awk 'NR > 1 && !/^#/ { exit } NR > 1' "$0" | sed 's/^# \{0,1\}//'; }

CMD="${1:-}"
[ $# -gt 0 ] && shift
case "$CMD" in
  setup|bind|unbind|teardown|status) ;;
  -h|--help) usage; exit 0 ;;
  --version) echo "depthcue-usb-gadget.sh $VERSION"; exit 0 ;;
  *) echo "depthcue-usb-gadget: unknown command '$CMD' (setup, bind, unbind, teardown, status; --help)" >&2; exit 2 ;;
esac
GADGET=depthcue
FUNC=depthcue
FFS_DIR=""
VID=0x1209
PID=0x0001
SERIAL="$(hostname 2>/dev/null || echo depthcue)"
MANUFACTURER=depthcue
PRODUCT="depthcue stereo camera"
MAX_POWER=250
UDC=auto
OWNER=""
IF_SET_UP=0


die() { echo "depthcue-usb-gadget: $*" >&2; exit 1; }

while [ $# -gt 0 ]; do
  case "$1" in
    --gadget) GADGET="$2"; shift 2 ;;
    --function) FUNC="$2"; shift 2 ;;
    --ffs-dir) FFS_DIR="$2"; shift 2 ;;
    --vid) VID="$2"; shift 2 ;;
    --pid) PID="$2"; shift 2 ;;
    --serial) SERIAL="$2"; shift 2 ;;
    --manufacturer) MANUFACTURER="$2"; shift 2 ;;
    --product) PRODUCT="$2"; shift 2 ;;
    --max-power) MAX_POWER="$2"; shift 2 ;;
    --udc) UDC="$2"; shift 2 ;;
    --owner) OWNER="$2"; shift 2 ;;
    --if-set-up) IF_SET_UP=1; shift ;;
    -h|--help) usage; exit 0 ;;
    *) echo "depthcue-usb-gadget: unknown argument '$1'" >&2; usage >&2; exit 2 ;;
  esac
done
[ -n "$FFS_DIR" ] || FFS_DIR="/dev/usb-ffs/$FUNC"
case "$VID$PID" in *[!0-9a-fA-Fx]*) echo "depthcue-usb-gadget: --vid/--pid must be hex (0x1209)" >&2; exit 2 ;; esac
case "$MAX_POWER" in ''|*[!0-9]*) echo "depthcue-usb-gadget: --max-power must be a number of mA" >&2; exit 2 ;; esac

# configfs: where it is mounted, or mount it.
configfs_root() {
  root=$(awk '$3 == "configfs" { print $2; exit }' /proc/mounts)
  if [ -z "$root" ]; then
    mount -t configfs none /sys/kernel/config 2>/dev/null || die "cannot mount configfs at /sys/kernel/config"
    root=/sys/kernel/config
  fi
  echo "$root"
}
# bind/unbind --if-set-up: nothing to do without a gadget (USB not used here).
if [ "$IF_SET_UP" = 1 ] && { [ "$CMD" = bind ] || [ "$CMD" = unbind ]; }; then
  root=$(awk '$3 == "configfs" { print $2; exit }' /proc/mounts)
  if [ -z "$root" ] || [ ! -d "$root/usb_gadget/$GADGET" ]; then
    echo "depthcue-usb-gadget: no gadget $GADGET set up: nothing to $CMD"
    exit 0
  fi
fi
MOUNT_OPTS=""
if [ -n "$OWNER" ]; then
  uid=$(id -u "$OWNER" 2>/dev/null) || { echo "depthcue-usb-gadget: --owner: no user '$OWNER'" >&2; exit 2; }
  gid=$(id -g "$OWNER")
  MOUNT_OPTS="-o uid=$uid,gid=$gid,rmode=0750,fmode=0600"
fi
CFG=$(configfs_root)
if [ ! -d "$CFG/usb_gadget" ]; then
  modprobe libcomposite 2>/dev/null || true
  [ -d "$CFG/usb_gadget" ] || die "no $CFG/usb_gadget: the kernel has no USB gadget configfs (libcomposite)"
fi
G="$CFG/usb_gadget/$GADGET"

put() {  # put FILE VALUE
  printf '%s\n' "$2" > "$1" || die "writing '$2' to $1 failed"
}
is_mounted() { awk -v d="$1" '$2 == d && $3 == "functionfs" { f = 1 } END { exit !f }' /proc/mounts; }
bound_udc() { [ -f "$G/UDC" ] && cat "$G/UDC" || true; }

case "$CMD" in
  setup)
    mkdir -p "$G" || die "mkdir $G failed"
    if [ -n "$(bound_udc)" ]; then
      echo "depthcue-usb-gadget: $GADGET is bound to $(bound_udc); attributes left as they are"
    else
      put "$G/idVendor" "$VID"
      put "$G/idProduct" "$PID"
      put "$G/bcdUSB" 0x0200
      put "$G/bcdDevice" 0x0100
      mkdir -p "$G/strings/0x409"
      put "$G/strings/0x409/manufacturer" "$MANUFACTURER"
      put "$G/strings/0x409/product" "$PRODUCT"
      put "$G/strings/0x409/serialnumber" "$SERIAL"
      mkdir -p "$G/configs/c.1/strings/0x409"
      put "$G/configs/c.1/strings/0x409/configuration" "depthcue"
      put "$G/configs/c.1/MaxPower" "$MAX_POWER"
    fi
    mkdir -p "$G/functions/ffs.$FUNC" || die "mkdir $G/functions/ffs.$FUNC failed (is usb_f_fs available?)"
    [ -e "$G/configs/c.1/ffs.$FUNC" ] || ln -s "$G/functions/ffs.$FUNC" "$G/configs/c.1/" \
      || die "linking ffs.$FUNC into configs/c.1 failed"
    mkdir -p "$FFS_DIR"
    # Mounted already (set up by hand, or by an earlier setup without --owner) but
    # owned by someone else than --owner asks: mount it again with the owner, or
    # the serving process (depthcued as its user) cannot open ep0. FunctionFS does
    # not list its mount options in /proc/mounts, so ep0's owner tells.
    if [ -n "$OWNER" ] && is_mounted "$FFS_DIR" && [ "$(stat -c %u:%g "$FFS_DIR/ep0" 2>/dev/null)" != "$uid:$gid" ]; then
      [ -z "$(bound_udc)" ] || die "FunctionFS at $FFS_DIR is not owned by $OWNER and $GADGET is bound to $(bound_udc): stop the serving process and run $0 unbind first"
      while is_mounted "$FFS_DIR"; do  # every FunctionFS mounted there (mounts can stack)
        umount "$FFS_DIR" || die "FunctionFS at $FFS_DIR is not owned by $OWNER and cannot be unmounted: is a process (depthcued) still holding it?"
      done
      echo "depthcue-usb-gadget: FunctionFS at $FFS_DIR was not owned by $OWNER: mounted again"
    fi
    # shellcheck disable=SC2086 # MOUNT_OPTS is empty or "-o LIST"
    is_mounted "$FFS_DIR" || mount -t functionfs $MOUNT_OPTS "$FUNC" "$FFS_DIR" \
      || die "mount -t functionfs $MOUNT_OPTS $FUNC $FFS_DIR failed"
    echo "depthcue-usb-gadget: gadget $G ($VID:$PID serial '$SERIAL'), FunctionFS at $FFS_DIR"
    ;;
  bind)
    [ -d "$G" ] || die "no gadget $G: run setup first"
    if [ -n "$(bound_udc)" ]; then echo "depthcue-usb-gadget: already bound to $(bound_udc)"; exit 0; fi
    if [ "$UDC" = auto ]; then
      UDC=$(ls /sys/class/udc 2>/dev/null | head -1)
      [ -n "$UDC" ] || die "no USB device controller in /sys/class/udc"
    fi
    printf '%s\n' "$UDC" > "$G/UDC" \
      || die "binding $GADGET to $UDC failed (descriptors not written yet? start the serving process first)"
    echo "depthcue-usb-gadget: $GADGET bound to $UDC"
    ;;
  unbind)
    [ -d "$G" ] || die "no gadget $G"
    [ -z "$(bound_udc)" ] || printf '\n' > "$G/UDC" || die "unbinding $GADGET failed"
    echo "depthcue-usb-gadget: $GADGET unbound"
    ;;
  teardown)
    [ -d "$G" ] || { echo "depthcue-usb-gadget: no gadget $G"; exit 0; }
    [ -z "$(bound_udc)" ] || printf '\n' > "$G/UDC" || die "unbinding $GADGET failed"
    if is_mounted "$FFS_DIR"; then
      umount "$FFS_DIR" || die "umount $FFS_DIR failed: is the serving process (depthcued) still running?"
    fi
    rm -f "$G/configs/c.1/ffs.$FUNC"
    rmdir "$G/functions/ffs.$FUNC" 2>/dev/null || die "rmdir $G/functions/ffs.$FUNC failed"
    # The rest only if no other function is left in the gadget.
    if [ -z "$(ls "$G/functions" 2>/dev/null)" ]; then
      rmdir "$G/configs/c.1/strings/0x409" "$G/configs/c.1" "$G/strings/0x409" "$G" 2>/dev/null \
        || die "removing $G failed"
    fi
    echo "depthcue-usb-gadget: $G removed"
    ;;
  status)
    [ -d "$G" ] || { echo "no gadget $G"; exit 1; }
    u=$(bound_udc)
    echo "gadget   $G"
    echo "ids      $(cat "$G/idVendor"):$(cat "$G/idProduct") serial '$(cat "$G/strings/0x409/serialnumber" 2>/dev/null)'"
    echo "function ffs.$FUNC, FunctionFS $(is_mounted "$FFS_DIR" && echo "mounted at $FFS_DIR" || echo "not mounted at $FFS_DIR")"
    if [ -n "$u" ]; then
      echo "UDC      $u, state $(cat "/sys/class/udc/$u/state" 2>/dev/null || echo '?'), speed $(cat "/sys/class/udc/$u/current_speed" 2>/dev/null || echo '?')"
    else
      echo "UDC      (not bound)"
    fi
    ;;
esac

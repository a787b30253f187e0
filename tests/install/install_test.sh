#!/usr/bin/env bash
# The installed tree as an integrator meets it: `cmake --install BUILD --prefix P`
# into a fresh temporary folder, its layout, then programs built outside the project
# against it (C++ and C with find_package(depthcue) and CMAKE_PREFIX_PATH=P, C once
# more with pkg-config) run against the installed depthcued, started here on
# loopback with its test-pattern camera; the installed tools, the plugin and the
# Python package load from the prefix (their run paths) and say the version.
#
# tests/install/CMakeLists.txt sets the environment:
#   BUILD_DIR SOURCE_DIR WORK_DIR VERSION SOVERSION LIBDIR PYTHON_DIR CMAKE GENERATOR CC CXX
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
say() { echo "install-test: $*"; }
die() { echo "install-test: FAIL: $*" >&2; exit 1; }

rm -rf "$WORK_DIR"
mkdir -p "$WORK_DIR"
# Staged under DESTDIR, so that an install() rule with an absolute destination
# lands in the work folder (and fails the check below) instead of on this machine;
# the tree is then used where it lies, not at its prefix (it must be relocatable).
root=$WORK_DIR/root
prefix=$root/opt/depthcue
libdir=$prefix/$LIBDIR

say "DESTDIR=$root cmake --install $BUILD_DIR --prefix /opt/depthcue"
DESTDIR=$root "$CMAKE" --install "$BUILD_DIR" --prefix /opt/depthcue > "$WORK_DIR/install.log" ||
  { cat "$WORK_DIR/install.log"; die "cmake --install"; }
# Everything under the prefix.
outside=$(cd "$root" && find . \( -type f -o -type l \) | sed 's|^\.||' | grep -v "^/opt/depthcue/" || true)
[ -z "$outside" ] || die "installed outside the prefix: $outside"

# The layout.
for f in bin/depthcued bin/depthcue-ctl bin/depthcue-usb-gadget.sh \
         "$LIBDIR/libdepthcue_host.so.$VERSION" "$LIBDIR/libdepthcue_host.so.$SOVERSION" "$LIBDIR/libdepthcue_host.so" \
         "$LIBDIR/libdepthcue_host_c.so.$VERSION" "$LIBDIR/libdepthcue_host_c.so" "$LIBDIR/libdepthcue_core.a" \
         include/depthcue/host/device.h include/depthcue/host/depthcue_c.h include/depthcue/version.h \
         include/depthcue/protocol/types.h include/depthcue/v1/control.proto include/depthcue/v1/control.pb.h \
         "$LIBDIR/cmake/depthcue/depthcueConfig.cmake" "$LIBDIR/cmake/depthcue/depthcueConfigVersion.cmake" \
         "$LIBDIR/cmake/depthcue/depthcueTargets.cmake" "$LIBDIR/pkgconfig/depthcue-host-c.pc" \
         lib/udev/rules.d/70-depthcue.rules; do
  [ -e "$prefix/$f" ] || die "not installed: $f"
done
grep -q "^#define DEPTHCUE_VERSION_STRING \"$VERSION\"$" "$prefix/include/depthcue/version.h" ||
  die "include/depthcue/version.h does not say $VERSION"
# The sonames follow the version; the C ABI needs the SDK's library and exports
# nothing but depthcue_*.
for lib in libdepthcue_host libdepthcue_host_c; do
  grep -q "Library soname: \[$lib.so.$SOVERSION\]" <<< "$(readelf -d "$libdir/$lib.so")" || die "$lib.so: soname is not $lib.so.$SOVERSION"
done
grep -q "NEEDED.*\[libdepthcue_host.so.$SOVERSION\]" <<< "$(readelf -d "$libdir/libdepthcue_host_c.so")" ||
  die "libdepthcue_host_c.so does not use libdepthcue_host.so"
extra=$(nm -D --defined-only "$libdir/libdepthcue_host_c.so" | awk '{print $NF}' | grep -v '^depthcue_' || true)
[ -z "$extra" ] || die "libdepthcue_host_c.so exports more than depthcue_*: $extra"
# One copy of the protocol's schema: only libdepthcue_host.so holds the generated
# descriptor tables (a second copy in a process aborts it).
grep -q descriptor_table_depthcue_2fv1_2fcontrol_2eproto <<< "$(nm -D --defined-only "$libdir/libdepthcue_host.so")" ||
  die "libdepthcue_host.so does not carry the schema"
for other in "$libdir/libdepthcue_host_c.so" "$libdir"/gstreamer-1.0/libgstdepthcue.so \
             "$prefix/$PYTHON_DIR"/depthcue/_depthcue*.so "$prefix/bin/depthcue-ctl"; do
  [ -e "$other" ] || continue
  if grep -q descriptor_table_depthcue_ <<< "$(nm --defined-only "$other" 2>/dev/null)"; then
    die "$other holds a copy of the schema"
  fi
done

# The installed programs run from the prefix and say the version.
for p in "$prefix"/bin/*; do
  out=$(timeout 30 "$p" --version 2>&1) || die "$p --version: $out"
  [ "$out" = "$(basename "$p") $VERSION" ] || die "$p --version printed '$out'"
done
say "layout, sonames, exports and --version of $(ls "$prefix/bin" | wc -l) programs: ok"

# The consumers, built outside the project against the prefix only.
common=(-G "$GENERATOR" -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$prefix" -DEXPECTED_VERSION="$VERSION"
        -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF -DCMAKE_FIND_USE_SYSTEM_PACKAGE_REGISTRY=OFF)
"$CMAKE" -S "$here/consumer_cpp" -B "$WORK_DIR/consumer_cpp" -DCMAKE_CXX_COMPILER="$CXX" "${common[@]}" \
  > "$WORK_DIR/consumer_cpp.log" 2>&1 || { cat "$WORK_DIR/consumer_cpp.log"; die "configuring the C++ consumer"; }
"$CMAKE" --build "$WORK_DIR/consumer_cpp" >> "$WORK_DIR/consumer_cpp.log" 2>&1 ||
  { cat "$WORK_DIR/consumer_cpp.log"; die "building the C++ consumer"; }
"$CMAKE" -S "$here/consumer_c" -B "$WORK_DIR/consumer_c" -DCMAKE_C_COMPILER="$CC" "${common[@]}" \
  > "$WORK_DIR/consumer_c.log" 2>&1 || { cat "$WORK_DIR/consumer_c.log"; die "configuring the C consumer"; }
"$CMAKE" --build "$WORK_DIR/consumer_c" >> "$WORK_DIR/consumer_c.log" 2>&1 ||
  { cat "$WORK_DIR/consumer_c.log"; die "building the C consumer"; }
pc_version=$(PKG_CONFIG_PATH="$libdir/pkgconfig" pkg-config --modversion depthcue-host-c) || die "pkg-config depthcue-host-c"
[ "$pc_version" = "$VERSION" ] || die "depthcue-host-c.pc says version $pc_version"
# shellcheck disable=SC2046  # pkg-config's flags are words
"$CC" -std=c99 -Wall -Wextra -Wpedantic -Werror -o "$WORK_DIR/consumer_c_pkgconfig" "$here/consumer_c/consumer.c" \
  $(PKG_CONFIG_PATH="$libdir/pkgconfig" pkg-config --cflags --libs depthcue-host-c) \
  -Wl,-rpath,"$(PKG_CONFIG_PATH="$libdir/pkgconfig" pkg-config --variable=libdir depthcue-host-c)" ||
  die "building the C consumer with pkg-config"
say "consumers built (C++ and C with find_package, C with pkg-config)"

# The installed depthcued on loopback.
ready=$WORK_DIR/ready.json
"$prefix/bin/depthcued" --source test-pattern --size 160x120 --fps 20 --listen tcp://127.0.0.1:0 \
  --discovery-port 0 --ready-file "$ready" --backend cpu --config-dir "$WORK_DIR/cfg" > "$WORK_DIR/depthcued.log" 2>&1 &
daemon=$!
trap 'kill "$daemon" 2>/dev/null; wait "$daemon" 2>/dev/null || true' EXIT
for _ in $(seq 300); do
  [ -s "$ready" ] && break
  kill -0 "$daemon" 2>/dev/null || { cat "$WORK_DIR/depthcued.log"; die "depthcued exited"; }
  sleep 0.1
done
[ -s "$ready" ] || { cat "$WORK_DIR/depthcued.log"; die "depthcued wrote no ready file in 30 s"; }
uri=$(sed -n 's/.*"control_uri": "\([^"]*\)".*/\1/p' "$ready")
say "depthcued at $uri"

for c in "$WORK_DIR/consumer_cpp/consumer_cpp" "$WORK_DIR/consumer_c/consumer_c" "$WORK_DIR/consumer_c_pkgconfig"; do
  timeout 60 "$c" "$uri" || die "$(basename "$c") against the device"
done
info=$(timeout 30 "$prefix/bin/depthcue-ctl" --device "$uri" info) || die "depthcue-ctl info: $info"
grep -q "^firmware: *$VERSION$" <<< "$info" || die "depthcue-ctl info does not show firmware $VERSION: $info"

# The plugin and the Python package from the prefix, where this build has them.
plugin="$libdir/gstreamer-1.0/libgstdepthcue.so"
if [ -e "$plugin" ] && command -v gst-inspect-1.0 > /dev/null; then
  out=$(GST_REGISTRY_1_0="$WORK_DIR/registry.bin" GST_PLUGIN_SYSTEM_PATH_1_0="" GST_PLUGIN_PATH_1_0="" \
        timeout 60 gst-inspect-1.0 "$plugin" 2>&1) || die "gst-inspect-1.0 $plugin: $out"
  grep -Eq "^ *Version +$VERSION$" <<< "$out" || die "the installed plugin does not say version $VERSION: $out"
  say "the installed plugin loads: version $VERSION"
fi
if compgen -G "$prefix/$PYTHON_DIR/depthcue/_depthcue*.so" > /dev/null; then
  out=$(PYTHONPATH="$prefix/$PYTHON_DIR" timeout 60 python3 -c 'import depthcue; print(depthcue.__version__)' 2>&1) ||
    die "import depthcue from the prefix: $out"
  [ "$out" = "$VERSION" ] || die "depthcue.__version__ is '$out'"
  say "the installed Python package imports: version $VERSION"
fi
say "ok"

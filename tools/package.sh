#!/usr/bin/env bash
# Writes the Debian packages of a build into BUILD/packages/ (docs/PACKAGING.md)
# and checks each with lintian.
#   tools/package.sh [BUILD] [--no-build] [--no-lintian]      (BUILD: default build)
# The build is configured for the prefix /usr first where it is not (the packages'
# layout: libraries in /usr/lib/<multiarch> without a run path, /etc/default/depthcued),
# and set back to its own prefix when this script ends, then built (everything: cpack installs every component; --no-build when the caller
# built what the packages hold), then cpack -G DEB writes one .deb per install
# component. lintian (where installed) runs on each; any error fails this script,
# warnings are printed. The findings the packages keep are overridden, each with its
# reason, in device/systemd/debian/lintian/.
# Exit status: 0 packages written (and lintian found no error), 1 otherwise, 2 bad usage.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=build
BUILD_IT=1
LINTIAN=1
for a in "$@"; do
  case "$a" in
    --no-build) BUILD_IT=0 ;;
    --no-lintian) LINTIAN=0 ;;
    -h|--help) sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) echo "package.sh: unknown option '$a'" >&2; exit 2 ;;
    *) BUILD="$a" ;;
  esac
done
[ -f "$BUILD/CMakeCache.txt" ] || { echo "package.sh: $BUILD is not a configured build (no CMakeCache.txt)" >&2; exit 2; }
BUILD=$(cd "$BUILD" && pwd)

prefix=$(sed -n 's/^CMAKE_INSTALL_PREFIX:[A-Z]*=//p' "$BUILD/CMakeCache.txt")
if [ "$prefix" != /usr ]; then
  echo "package.sh: configuring $BUILD for the prefix /usr (was ${prefix:-unset}) while it packages"
  cmake "$BUILD" -DCMAKE_INSTALL_PREFIX=/usr > "$BUILD/package-configure.log"
  # The build goes back to its prefix afterwards, also on failure: `cmake --install
  # BUILD --prefix P` (the install test) needs the run paths a /usr build leaves out.
  # The prefix changes no build rule, so neither step rebuilds anything.
  restore_prefix() {
    cmake "$BUILD" -DCMAKE_INSTALL_PREFIX="${prefix:-/usr/local}" >> "$BUILD/package-configure.log" ||
      echo "package.sh: could not set $BUILD's prefix back to ${prefix:-/usr/local}" >&2
  }
  trap restore_prefix EXIT
fi
if [ "$BUILD_IT" = 1 ]; then
  cmake --build "$BUILD" -j "$(nproc)"
fi

out="$BUILD/packages"
rm -rf "$out"
mkdir -p "$out"
(cd "$BUILD" && cpack -G DEB -B "$out" > "$out/cpack.log" 2>&1) || { cat "$out/cpack.log" >&2; exit 1; }
rm -rf "$out/_CPack_Packages"
ls "$out"/*.deb > /dev/null 2>&1 || { echo "package.sh: cpack wrote no .deb" >&2; cat "$out/cpack.log" >&2; exit 1; }
for d in "$out"/*.deb; do
  echo "package.sh: $(basename "$d"): $(dpkg-deb -f "$d" Depends)"
done

if [ "$LINTIAN" = 1 ]; then
  if ! command -v lintian > /dev/null; then
    echo "package.sh: lintian is not installed (tools/setup.sh installs it): not checked"
  else
    # --fail-on error: warnings are printed, not fatal (each one kept is overridden
    # with its reason or said in docs/PACKAGING.md).
    lintian --fail-on error --tag-display-limit 0 --display-info "$out"/*.deb | tee "$out/lintian.txt"
    echo "package.sh: lintian: $(grep -c '^E:' "$out/lintian.txt" || true) errors, $(grep -c '^W:' "$out/lintian.txt" || true) warnings, $(grep -c '^I:' "$out/lintian.txt" || true) notes"
  fi
fi
echo "package.sh: packages in $out"

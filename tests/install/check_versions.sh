#!/usr/bin/env bash
# Every program answers --version with "NAME VERSION" (one line, exit 0), VERSION
# being the project's (CMake's PROJECT_VERSION, given by tests/install/CMakeLists.txt).
#   check_versions.sh VERSION NAME=PROGRAM...
set -euo pipefail
version=$1
shift
[ $# -gt 0 ] || { echo "check_versions: no programs given" >&2; exit 2; }
failed=0
for pair in "$@"; do
  name=${pair%%=*}
  program=${pair#*=}
  out=$(timeout 30 "$program" --version 2>&1) && rc=0 || rc=$?
  want="$name $version"
  if [ $rc -ne 0 ] || [ "$out" != "$want" ]; then
    echo "FAIL $program --version: exit $rc, printed '$out', want '$want'" >&2
    failed=1
  else
    echo "ok   $out"
  fi
done
exit $failed

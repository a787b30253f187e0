# Sourced by .ci/run and the scripts it runs: `ci_step NAME command...` runs the
# command and prints how long it took, wall and CPU (user + sys of every process it
# waited for: compilers, tests, the programs they start), as
#   ci: step NAME took W s (CPU C s)
# so that a CI log shows where its time goes. The CPU figure depends little on how
# loaded the machine is; on a free 2-core machine the wall is at least CPU / 2.
# DEPTHCUE_CI_SKIP="NAME ..." skips those steps (a line says so).
# A failing command fails the step with its status (set -e in the caller stops there).

# The children's CPU seconds so far (bash's `times`: its second line), in centiseconds.
_ci_children_cs() {
  local line u s f
  # `times` in a command substitution would report that subshell's children: none.
  f=$(mktemp)
  times > "$f"
  line=$(sed -n 2p "$f")
  rm -f "$f"
  u=${line%% *}
  s=${line##* }
  _ci_to_cs "$u"
  local ucs=$_ci_cs
  _ci_to_cs "$s"
  _ci_cs=$((ucs + _ci_cs))
}
# "1m2.345s" -> 6234 (centiseconds) in _ci_cs.
_ci_to_cs() {
  local v=${1%s} m sec
  m=${v%%m*}
  sec=${v#*m}
  local whole=${sec%%.*} frac=${sec#*.}
  frac=${frac:0:2}
  _ci_cs=$(( (10#$m * 60 + 10#$whole) * 100 + 10#${frac:-0} ))
}

ci_step() {
  local name=$1
  shift
  case " ${DEPTHCUE_CI_SKIP:-} " in
    *" $name "*)
      echo "ci: step $name skipped (DEPTHCUE_CI_SKIP)"
      return 0
      ;;
  esac
  local t0 c0 rc=0
  t0=$(date +%s)
  _ci_children_cs
  c0=$_ci_cs
  "$@" || rc=$?
  _ci_children_cs
  local cpu=$((_ci_cs - c0))
  echo "ci: step $name took $(($(date +%s) - t0)) s (CPU $((cpu / 100)).$(printf %02d $((cpu % 100))) s)$([ "$rc" = 0 ] || echo ", failed: status $rc")"
  return "$rc"
}

#!/usr/bin/env bash
# The SGM's GPU checks with programs built on the development machine (preset
# gpu-machine) and carried, so the call spends no device time on the build:
#
#   # here:   cmake --preset gpu-machine && cmake --build build-gpu --target \
#   #           depthcue_stereo_gpu_tests depthcue-bench depthcue-eval
#   #         mkdir -p .carry/bin && cp <the three> .carry/bin && strip .carry/bin/depthcue*
#   #         cp libcudart.so.13 libgomp.so.1 (from ldd) .carry/bin
#   #         tar -C .carry -cJf .carry/bin.tar.xz bin
#   #         build/tools/eval/depthcue-stereo-convert --data ../shared/data/stereo --out .carry/stereo
#   # there:  tools/gpu/run_carried_sgm.sh   (carry [".carry/bin.tar.xz", ".carry/stereo"])
#
# Steps, each under a time limit, a failed one not stopping the rest: the GPU
# parity tests; depthcue-bench --suite sgm (DEPTHCUE_SGM_SWEEP=1 in the
# environment adds the launch-shape sweeps); depthcue-eval --backend cuda over
# .carry/stereo; compute-sanitizer memcheck on the line-group and concurrent-pass
# cases (DEPTHCUE_MEMCHECK_FILTER, a gtest filter, overrides them). Logs in $OUT
# (or ./gpu-sgm-out): gpu.txt, tests.log, bench.log, bench.json, eval.json,
# eval.err, memcheck.log. Exit 0 when every step passed.
set -u -o pipefail
OUT="${OUT:-$PWD/gpu-sgm-out}"
mkdir -p "$OUT"
FAIL=0
say() { printf '[carried-sgm %s] %s\n' "$(date -u +%H:%M:%S)" "$*"; }

if [ -f .carry/bin.tar.xz ]; then tar -C .carry -xJf .carry/bin.tar.xz; fi
BIN="$PWD/.carry/bin"
export LD_LIBRARY_PATH="$BIN${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
{ nvidia-smi --query-gpu=name,driver_version,memory.total,clocks.max.sm --format=csv,noheader; date -u; } >"$OUT/gpu.txt" 2>&1
say "$(head -1 "$OUT/gpu.txt")"

say "GPU parity tests"
timeout 240 "$BIN/depthcue_stereo_gpu_tests" >"$OUT/tests.log" 2>&1 || FAIL=1
grep -E '^\[  (PASSED|FAILED)' "$OUT/tests.log" | head -20

say "depthcue-bench --suite sgm"
timeout 300 "$BIN/depthcue-bench" --suite sgm --reps "${DEPTHCUE_BENCH_REPS:-10}" --warmup 3 \
  --json "$OUT/bench.json" >"$OUT/bench.log" 2>&1 || FAIL=1

if [ -d .carry/stereo ]; then
  say "depthcue-eval --backend cuda over .carry/stereo"
  timeout 150 "$BIN/depthcue-eval" --data .carry/stereo --backend cuda --json >"$OUT/eval.json" 2>"$OUT/eval.err" || FAIL=1
  say "eval records: $(grep -c '"map"' "$OUT/eval.json")"
fi

if command -v compute-sanitizer >/dev/null; then
  F="${DEPTHCUE_MEMCHECK_FILTER:-GpuParity.LineGroupShapes:GpuParity.SeparateWta*:GpuParity.EightPaths64Disparities}"
  say "compute-sanitizer memcheck: $F"
  timeout 200 compute-sanitizer --tool memcheck --error-exitcode 9 "$BIN/depthcue_stereo_gpu_tests" \
    --gtest_filter="$F" >"$OUT/memcheck.log" 2>&1
  rc=$?
  echo "memcheck rc=$rc" >>"$OUT/memcheck.log"
  [ $rc -eq 0 ] || FAIL=1
  tail -4 "$OUT/memcheck.log"
fi
say "done, fail=$FAIL"
exit $FAIL

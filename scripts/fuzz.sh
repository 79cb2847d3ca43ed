#!/usr/bin/env bash
# Fuzzes every reader, the ONNX model loader and the pipeline with libFuzzer for a bounded time
# each (default 60 s; FUZZ_SECONDS=600 scripts/fuzz.sh for longer, or name targets:
# scripts/fuzz.sh pcd poses_csv; FUZZ_RUNS=N also stops each target after N executions).
# Works on a copy of the seed corpus in out/fuzz/<target>/;
# crashes, leaks and timeouts land in out/fuzz/findings/<target>/ (turn each into a file under
# fuzz/regressions/<target>/ once fixed: ctest replays those). Prints runs per target.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=${FUZZ_SECONDS:-60}   # FUZZ_SUMMARY=FILE: where the table goes (default out/fuzz-summary.md)
runs=${FUZZ_RUNS:--1}         # -1: no limit but the time
targets=("$@")
[[ ${#targets[@]} -eq 0 ]] && targets=(pcd frame_dir detections_json results_json poses_csv board_yaml handeye_yaml pipeline_config arm_pairs arm_yaml onnx_model pipeline)
if [[ ! -x "$root/build-asan/fuzz/fuzz_pcd" ]]; then
  POMONA_JOBS=${POMONA_JOBS:-2} "$root/scripts/test-sanitizers.sh" > /dev/null || true
  cmake --build "$root/build-asan" -j "${POMONA_JOBS:-2}" --target $(printf 'fuzz_%s ' "${targets[@]}")
fi
export ASAN_OPTIONS="detect_leaks=1"
export LSAN_OPTIONS="suppressions=$root/fuzz/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
status=0
summary="${FUZZ_SUMMARY:-$root/out/fuzz-summary.md}"
mkdir -p "$(dirname "$summary")"
printf '| target | seconds | runs | result |\n|---|---|---|---|\n' > "$summary"
for t in "${targets[@]}"; do
  work="$root/out/fuzz/$t"; findings="$root/out/fuzz/findings/$t"
  mkdir -p "$work" "$findings"
  cp -n "$root/fuzz/corpus/$t/"* "$work/" 2>/dev/null || true
  log="$root/out/fuzz/$t.log"
  if "$root/build-asan/fuzz/fuzz_$t" "$work" -max_total_time="$seconds" -runs="$runs" -timeout=10 -rss_limit_mb=2048 \
       -artifact_prefix="$findings/" -print_final_stats=1 > "$log" 2>&1; then
    result=clean
  else
    result="FINDING (see $log)"; status=1
  fi
  done_runs=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -oE '[0-9]+$' || echo "?")
  printf '| %s | %s | %s | %s |\n' "$t" "$seconds" "$done_runs" "$result" | tee -a "$summary"
done
exit $status

#!/usr/bin/env bash
# Runs every benchmark in bench/ (Release build) and writes their markdown to out/bench/.
# docs/benchmarks.md quotes these tables (the soak takes ~10 minutes). Needs ../shared/data/applebbch81 (and 76) for bench_detect.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/build.sh"
out="$root/out/bench"
mkdir -p "$out"
b="$root/build/bench"
"$b/bench_localize" --scenes 12 --apples 20 > "$out/localize.md"
"$b/bench_plan" --trees 8 --leafy-trees 24 > "$out/plan.md"
"$b/bench_pipeline" --frames 20 > "$out/pipeline.md"
"$b/bench_unorganized" --scenes 10 --views 6 > "$out/unorganized.md"
/usr/bin/python3 "$root/bench/bench_batch.py" --pomona "$root/build/apps/pomona" --frames 20 --repeats 3 > "$out/batch.md"
"$b/bench_handeye" --trials 300 --image-trials 100 --suggest-trials 100 > "$out/handeye.md"
"$b/bench_soak" --frames 10000 > "$out/soak.md"
data="${POMONA_DATA:-$root/../shared/data}"
if [[ -d "$data/applebbch81" ]]; then
  sets=("$data/applebbch81"); [[ -d "$data/applebbch76" ]] && sets+=("$data/applebbch76")
  "$b/bench_detect" --data "${sets[@]}" --sizes 448 > "$out/detect.md"
fi
echo "benchmarks written to $out"

#!/usr/bin/env bash
# One shard of a batch analysis per Slurm array task (docs/batch.md):
#
#   sbatch --array=1-64 scripts/analyze-slurm.sbatch inputs.txt results/ [ANALYZE_OPTIONS...]
#   sbatch --dependency=afterany:JOBID --wrap \
#     "pomona report merge results/shards/*.json --out results/results.json --csv results/fruits.csv --report results/report.html"
#
# inputs.txt lists frame directories and .pcd files (or directories of them), one per line.
# Every task reads the whole list, sorts it and analyses block K of N, so the array's size is
# the number of shards; task ids must be 1..N. Options after OUT_DIR go to `pomona analyze`
# (--sensor, --detector, --hand-eye, ...). Set POMONA to the program if it is not on PATH.
#SBATCH --job-name=pomona-analyze
#SBATCH --cpus-per-task=2
#SBATCH --mem=2G
#SBATCH --time=04:00:00
#SBATCH --output=pomona-analyze-%A_%a.log
set -euo pipefail
if [[ $# -lt 2 ]]; then
  echo "usage: sbatch --array=1-N $0 INPUT_LIST OUT_DIR [ANALYZE_OPTIONS...]" >&2
  exit 2
fi
list=$1
out=$2
shift 2
: "${SLURM_ARRAY_TASK_ID:?run as a Slurm array job (sbatch --array=1-N)}"
: "${SLURM_ARRAY_TASK_COUNT:?run as a Slurm array job (sbatch --array=1-N)}"
k=$SLURM_ARRAY_TASK_ID
n=$SLURM_ARRAY_TASK_COUNT
pomona=${POMONA:-pomona}
mkdir -p "$out/shards" "$out/images"
# Exit 1 = some inputs failed: they are error entries in the shard's results, which stay valid.
status=0
"$pomona" analyze --list "$list" --shard "$k/$n" --jobs "${SLURM_CPUS_PER_TASK:-2}" --quiet \
  --out "$out/shards/shard$k.json" --images "$out/images" "$@" || status=$?
if [[ $status -gt 1 ]]; then
  exit "$status"
fi

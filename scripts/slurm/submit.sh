#!/usr/bin/env bash
# Submit a legfeas job to Slurm as a job array: one shard per array task, all writing into one
# dataset directory. Each task runs `legfeas run JOB --shard-count N --output OUT`; legfeas
# reads its shard index from SLURM_ARRAY_TASK_ID and sizes its threads from
# --cpus-per-task (passed on as --threads).
#
#   scripts/slurm/submit.sh JOB.toml SHARDS OUT [extra sbatch options…]
#   scripts/slurm/submit.sh jobs/hyq_steps.toml 8 /scratch/$USER/hyq_steps --cpus-per-task=4 --time=02:00:00
#
# Prints the array job id; the tasks' logs go to OUT-slurm-logs/<job>_<index>.out. A shard that fails (or is killed) is resubmitted alone with
# `sbatch --array=<index> …` (see resubmit_failed below): it resumes from its finished chunks.
# N is a property of the sweep: always pass the same SHARDS when resubmitting.
set -euo pipefail
if [ $# -lt 3 ]; then
  echo "usage: $0 JOB.toml SHARDS OUT [sbatch options…]" >&2
  exit 2
fi
JOB=$1; SHARDS=$2; OUT=$3; shift 3
# The binary: $LEGFEAS, else `legfeas` on the PATH (cargo install --path .), else this
# checkout's target/release/legfeas (cargo build --release), as an absolute path.
if [ -z "${LEGFEAS:-}" ]; then
  if command -v legfeas >/dev/null 2>&1; then
    LEGFEAS=$(command -v legfeas)
  else
    LEGFEAS="$(cd "$(dirname "$0")/../.." && pwd)/target/release/legfeas"
  fi
fi
if [ ! -x "$LEGFEAS" ]; then
  echo "$0: no legfeas binary at $LEGFEAS: run cargo install --path . (or cargo build --release), or set LEGFEAS" >&2
  exit 2
fi
ARRAY=${ARRAY:-0-$((SHARDS - 1))}
# Logs beside the dataset (legfeas accepts only its own files inside OUT).
LOGS="${OUT%/}-slurm-logs"
mkdir -p "$LOGS"
# Validate the job before queueing anything (bad input is reported here, not in 8 log files).
"$LEGFEAS" plan "$JOB" > /dev/null
sbatch --parsable --array="$ARRAY" --job-name="legfeas-$(basename "$JOB" .toml)" \
  -o "$(cd "$LOGS" && pwd)/%A_%a.out" "$@" \
  --wrap "exec \"$LEGFEAS\" run \"$JOB\" --shard-count $SHARDS --output \"$OUT\" --quiet --threads \${SLURM_CPUS_PER_TASK:-0}"

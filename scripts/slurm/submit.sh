#!/usr/bin/env bash
# Submit a legfeas job to Slurm as a job array: one shard per array task, all writing into one
# dataset directory. Each task runs `legfeas run JOB --shard-count N --output OUT`; legfeas
# reads its shard index from SLURM_ARRAY_TASK_ID and sizes its threads from
# --cpus-per-task (passed on as --threads).
#
#   scripts/slurm/submit.sh JOB.toml SHARDS OUT [extra sbatch options…]
#   scripts/slurm/submit.sh jobs/hyq_steps.toml 8 /scratch/$USER/hyq_steps --cpus-per-task=4 --time=02:00:00
#
# Prints the array job id (one per round for adaptive samples, chained); the tasks' logs go to OUT-slurm-logs/<job>_<index>.out. A shard that fails (or is killed) is resubmitted alone with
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
PLAN=$("$LEGFEAS" plan "$JOB")
# Adaptive samples: round r is planned from the merged results of the rounds before it, so
# the rounds run as a chain of job arrays, each after the previous one succeeded
# (--dependency=afterok). Every array runs the same command: a shard does what its inputs
# allow and resumes the rest.
ROUNDS=$(printf '%s\n' "$PLAN" | sed -n 's/.*then \([0-9][0-9]*\) round(s).*/\1/p')
ARRAYS=$((${ROUNDS:-0} + 1))
DEP=()
for _ in $(seq 1 "$ARRAYS"); do
  ID=$(sbatch --parsable --array="$ARRAY" --job-name="legfeas-$(basename "$JOB" .toml)" \
    -o "$(cd "$LOGS" && pwd)/%A_%a.out" "${DEP[@]}" "$@" \
    --wrap "exec \"$LEGFEAS\" run \"$JOB\" --shard-count $SHARDS --output \"$OUT\" --quiet --threads \${SLURM_CPUS_PER_TASK:-0}")
  echo "$ID"
  DEP=(--dependency="afterok:${ID%%;*}")
done

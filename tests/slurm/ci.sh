#!/usr/bin/env bash
# The Slurm recipe, tested for real: installs Slurm and munge from Debian packages, starts a
# single-node cluster on 127.0.0.1 (munged + slurmctld + slurmd; proctrack/linuxproc,
# task/none, see shared/recipes/distributed.md), submits the example job as a 4-shard array
# with scripts/slurm/submit.sh, kills one shard on its first attempt, resubmits it, checks that
# the merged dataset equals a single-machine run row for row; then runs the adaptive example
# job as chained arrays (one per round) and compares it the same way; and stops the daemons by
# their PIDs. Every wait has a deadline. Where the packages cannot be installed the test is skipped
# with a message (exit 0).
#
#   bash tests/slurm/ci.sh target/release/legfeas
set -uo pipefail
cd "$(dirname "$0")/../.."
ROOT=$(pwd)
BIN=$(realpath "${1:-target/release/legfeas}")
W=$(mktemp -d /tmp/legfeas-slurm.XXXXXX)
PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null; done
  for p in "${PIDS[@]}"; do wait "$p" 2>/dev/null; done
}
trap cleanup EXIT
fail() { echo "slurm: FAIL: $*" >&2; tail -20 "$W"/logs/*.log 2>/dev/null >&2; exit 1; }
# until_ok SECONDS DESCRIPTION COMMAND…: poll every 0.2 s, fail after the deadline.
until_ok() {
  local secs=$1 what=$2; shift 2
  local end=$((SECONDS + secs))
  until "$@" > /dev/null 2>&1; do
    [ $SECONDS -lt $end ] || fail "timed out after ${secs}s waiting for $what"
    if sinfo -h -o %T 2>/dev/null | grep -qiE 'drain|down|inval'; then
      fail "the node went $(sinfo -h -o %T)"
    fi
    sleep 0.2
  done
}

if ! command -v sbatch > /dev/null || ! command -v munged > /dev/null; then
  echo "slurm: installing slurmctld slurmd slurm-client munge from Debian packages"
  printf '#!/bin/sh\nexit 101\n' > /usr/sbin/policy-rc.d 2>/dev/null && chmod +x /usr/sbin/policy-rc.d
  if ! { timeout 300 apt-get update -qq && DEBIAN_FRONTEND=noninteractive timeout 300 \
      apt-get install -y -q --no-install-recommends slurmctld slurmd slurm-client munge; } > "$W/apt.log" 2>&1; then
    rm -f /usr/sbin/policy-rc.d
    echo "slurm: SKIPPED: the Debian packages slurmctld/slurmd/slurm-client/munge cannot be installed here (see $W/apt.log)"
    exit 0
  fi
  rm -f /usr/sbin/policy-rc.d
fi

HOST=$(hostname -s)
mkdir -p "$W/munge" "$W/state" "$W/spool" "$W/logs" && chmod 700 "$W/munge"
cat > "$W/slurm.conf" <<CONF
ClusterName=legfeas-ci
SlurmctldHost=$HOST(127.0.0.1)
SlurmUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$W/munge/munge.socket
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
MailProg=/bin/true
SchedulerType=sched/backfill
SchedulerParameters=batch_sched_delay=0,sched_min_interval=0
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SlurmctldPort=6817
SlurmdPort=6818
StateSaveLocation=$W/state
SlurmdSpoolDir=$W/spool
SlurmctldPidFile=$W/slurmctld.pid
SlurmdPidFile=$W/slurmd.pid
SlurmctldLogFile=$W/logs/slurmctld.log
SlurmdLogFile=$W/logs/slurmd.log
NodeName=$HOST NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=1000 State=UNKNOWN
PartitionName=ci Nodes=ALL Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$W/slurm.conf
mungekey -c -k "$W/munge/munge.key" -f > /dev/null 2>&1 || fail "mungekey"
munged -F -f --key-file="$W/munge/munge.key" -S "$W/munge/munge.socket" \
  --pid-file="$W/munge/munged.pid" --log-file="$W/logs/munged.log" --seed-file="$W/munge/seed" &
PIDS+=($!)
until_ok 20 "munged" test -S "$W/munge/munge.socket"
slurmctld -D -c > "$W/logs/slurmctld.out" 2>&1 &
PIDS+=($!)
slurmd -D > "$W/logs/slurmd.out" 2>&1 &
PIDS+=($!)
until_ok 30 "the node to be idle" sh -c '[ "$(sinfo -h -o %T)" = idle ]'
echo "slurm: cluster up on $HOST (127.0.0.1)"

JOB="$ROOT/jobs/hyq_payload_knee.toml"     # 8 chunks: 4 shards of 2
"$BIN" run "$JOB" --output "$W/reference" --quiet || fail "the reference run"

# A legfeas that SIGKILLs itself in shard 2 on its first attempt (after starting), as a node
# loss or an OOM kill would.
cat > "$W/legfeas-flaky" <<SH
#!/usr/bin/env bash
if [ "\$1" = run ] && [ "\${SLURM_ARRAY_TASK_ID:-}" = 2 ] && [ ! -e "$W/killed-once" ]; then
  touch "$W/killed-once"
  "$BIN" "\$@" & sleep 0.05; kill -9 \$! 2>/dev/null; kill -9 \$\$
fi
exec "$BIN" "\$@"
SH
chmod +x "$W/legfeas-flaky"
export LEGFEAS="$W/legfeas-flaky"
OUT="$W/sharded"
JID=$(scripts/slurm/submit.sh "$JOB" 4 "$OUT" --cpus-per-task=1) || fail "sbatch"
echo "slurm: submitted array job $JID (4 shards)"
until_ok 90 "array job $JID to finish" sh -c "! squeue -h -j $JID | grep -q ."
FAILED=$(scontrol -o show job "$JID" | grep -v 'JobState=COMPLETED' | sed -n 's/.*ArrayTaskId=\([0-9]*\).*/\1/p' | paste -sd, -)
[ "$FAILED" = 2 ] || fail "expected shard 2 (only) to fail, got '$FAILED'"
echo "slurm: shard $FAILED was killed; resubmitting it"
JID2=$(ARRAY=$FAILED scripts/slurm/submit.sh "$JOB" 4 "$OUT" --cpus-per-task=1) || fail "sbatch (resubmit)"
until_ok 60 "resubmitted job $JID2 to finish" sh -c "! squeue -h -j $JID2 | grep -q ."
scontrol -o show job "$JID2" | grep -q 'JobState=COMPLETED' || fail "the resubmitted shard did not complete"
python3 - "$W/reference" "$OUT" <<'PY' || fail "the sharded dataset differs from the single-machine run"
import sys, glob, pyarrow.parquet as pq, pyarrow as pa
def table(d):
    t = pa.concat_tables([pq.read_table(f) for f in sorted(glob.glob(f"{d}/regions/*.parquet"))])
    t = t.drop(["compute_time_us"])
    return t.sort_by([("task_id", "ascending"), ("analysis", "ascending")])
a, b = table(sys.argv[1]), table(sys.argv[2])
assert a.num_rows == b.num_rows == 120, (a.num_rows, b.num_rows)
assert a.equals(b), "rows differ"
print(f"slurm: the merged dataset equals the single-machine run ({a.num_rows} rows)")
PY
ls "$OUT"/manifest/ | grep -q 'shard-3-of-4' || fail "no manifest of shard 3"

# Adaptive samples: one job array per round, chained (afterok), 3 shards; the merged rows and
# samples equal a single-machine run.
AJOB="$ROOT/jobs/hyq_stance_space.toml"
"$BIN" run "$AJOB" --output "$W/adaptive-reference" --quiet || fail "the adaptive reference run"
AIDS=$(scripts/slurm/submit.sh "$AJOB" 3 "$W/adaptive" --cpus-per-task=1) || fail "sbatch (adaptive)"
[ "$(echo "$AIDS" | wc -l)" = 4 ] || fail "expected 4 chained arrays (a CVT and 3 rounds), got: $AIDS"
echo "slurm: submitted the adaptive job as chained arrays $(echo $AIDS)"
until_ok 240 "the chained arrays to finish" sh -c "! squeue -h | grep -q ."
for id in $AIDS; do
  if scontrol -o show job "$id" | grep -v 'JobState=COMPLETED' | grep -q .; then
    fail "adaptive array $id did not complete"
  fi
done
python3 - "$W/adaptive-reference" "$W/adaptive" <<'PY' || fail "the sharded adaptive dataset differs from the single-machine run"
import sys, glob, pyarrow.parquet as pq, pyarrow as pa
def table(d):
    t = pa.concat_tables([pq.read_table(f) for f in sorted(glob.glob(f"{d}/regions/*.parquet"))])
    return t.drop(["compute_time_us"]).sort_by([("task_id", "ascending")])
a, b = table(sys.argv[1]), table(sys.argv[2])
assert a.num_rows == b.num_rows > 200, (a.num_rows, b.num_rows)
assert a.equals(b), "rows differ"
sa, sb = (pq.read_table(f"{d}/samples.parquet") for d in sys.argv[1:3])
assert sa.equals(sb), "samples.parquet differs"
print(f"slurm: the adaptive chain's dataset equals the single-machine run ({a.num_rows} rows, {sa.num_rows} samples)")
PY
echo "slurm: ok"

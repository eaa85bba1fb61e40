#!/usr/bin/env bash
# A real Slurm cluster: starts munged, slurmctld and slurmd on this machine (one node, ports on
# 127.0.0.1, everything in a temporary folder), runs scripts/slurm_sweep.sh as job arrays over a
# small study — once --array=0-3, once --array=1-4 — kills one task while it runs and resubmits
# it, merges, and checks the merged CSVs are byte-identical to a local `tunebench sweep` of the
# same study. Every daemon it started is stopped on exit (trap).
#
#   tests/slurm_test.sh build/tunebench
#
# Skipped (exit 77, shown by ctest as "Skipped") when Slurm or munge is not installed, or when not
# run as root (slurmd must be able to start jobs). Takes about 30 s.
set -u
BIN="$(realpath "$1")"
SRC="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

skip() {
  echo "slurm: SKIPPED: $*"
  exit 77
}
for tool in munged mungekey slurmctld slurmd sbatch squeue scancel sinfo flock; do
  command -v "$tool" > /dev/null 2>&1 ||
    skip "$tool is not installed (apt-get install slurmctld slurmd slurm-client munge; scripts/bootstrap.sh installs them)"
done
[ "$(id -u)" -eq 0 ] || skip "needs root (slurmd starts the jobs)"

# A clean environment: no Slurm job of an outer cluster, only ours.
for v in $(compgen -v SLURM_); do unset "$v"; done
WORK=$(mktemp -d /tmp/tunebench-slurm-XXXXXX)
chmod 755 "$WORK"
export SLURM_CONF="$WORK/slurm.conf"
PIDS=()          # every process this script started, stopped by cleanup
HOLDER=""
cleanup() {
  if [ -f "$SLURM_CONF" ] && [ ${#PIDS[@]} -gt 1 ]; then
    scancel --quiet --user=root > /dev/null 2>&1
    for _ in $(seq 1 50); do  # let the job steps end before their slurmd does
      [ -z "$(squeue -h 2> /dev/null)" ] && break
      sleep 0.2
    done
  fi
  [ -n "$HOLDER" ] && kill "$HOLDER" 2> /dev/null
  local i
  for ((i = ${#PIDS[@]} - 1; i >= 0; i--)); do kill "${PIDS[$i]}" 2> /dev/null; done
  for _ in $(seq 1 50); do
    local alive=0
    for p in "${PIDS[@]}"; do kill -0 "$p" 2> /dev/null && alive=1; done
    [ "$alive" -eq 0 ] && break
    sleep 0.1
  done
  for p in "${PIDS[@]}"; do kill -9 "$p" 2> /dev/null; done
  wait 2> /dev/null
  rm -rf "$WORK"
}
trap cleanup EXIT

pass=0
fail=0
check() {  # check NAME CONDITION...
  local name="$1"; shift
  if "$@"; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "FAILED: $name"; fi
}
die() {
  echo "slurm: FAILED: $*"
  for f in "$WORK"/*.log "$WORK"/slurm-*.out; do
    [ -f "$f" ] && { echo "--- $f"; tail -n 20 "$f"; }
  done
  exit 1
}

# Two free TCP ports on 127.0.0.1 (from /proc/net/tcp, no tools needed).
port_free() { ! grep -qi ":$(printf '%04X' "$1") " /proc/net/tcp /proc/net/tcp6 2> /dev/null; }
PORTS=()
for ((p = 20000 + $$ % 20000; ${#PORTS[@]} < 2; p++)); do
  port_free "$p" && PORTS+=("$p")
done

# munge with a generated key.
mungekey --create --keyfile="$WORK/munge.key" --bits=1024 > /dev/null 2>&1 || die "mungekey failed"
munged --foreground --force --key-file="$WORK/munge.key" --socket="$WORK/munge.sock" \
  --pid-file="$WORK/munged.pid" --log-file="$WORK/munged.log" --seed-file="$WORK/munged.seed" \
  > "$WORK/munged.log" 2>&1 &
PIDS+=($!)
for _ in $(seq 1 50); do [ -S "$WORK/munge.sock" ] && break; sleep 0.1; done
[ -S "$WORK/munge.sock" ] || die "munged did not start"

HOST=$(hostname -s)
mkdir -p "$WORK/state" "$WORK/spool"
cat > "$SLURM_CONF" <<EOF
ClusterName=tunebenchtest
SlurmctldHost=$HOST(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=${PORTS[0]}
SlurmdPort=${PORTS[1]}
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$WORK/munge.sock
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
SlurmctldLogFile=$WORK/slurmctld.log
SlurmdLogFile=$WORK/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
ReturnToService=2
KillWait=2
MinJobAge=300
NodeName=tbnode NodeAddr=127.0.0.1 NodeHostname=$HOST CPUs=$(nproc) State=UNKNOWN
PartitionName=tbtest Nodes=tbnode Default=YES MaxTime=INFINITE State=UP
EOF
slurmctld -D -f "$SLURM_CONF" > "$WORK/slurmctld.out" 2>&1 &
PIDS+=($!)
slurmd -D -N tbnode -f "$SLURM_CONF" > "$WORK/slurmd.out" 2>&1 &
PIDS+=($!)
for _ in $(seq 1 100); do
  [ "$(sinfo -h -o %t 2> /dev/null)" = "idle" ] && break
  sleep 0.2
done
[ "$(sinfo -h -o %t 2> /dev/null)" = "idle" ] || die "the node did not come up ($(sinfo -h 2>&1))"
echo "slurm: single-node cluster up (slurmctld :${PORTS[0]}, slurmd :${PORTS[1]})"

# The study: 8 short runs, 2 per shard of 4.
cat > "$WORK/study.toml" <<'TOML'
name = "slurm"
repetitions = 4
[config.scenario]
period = 0.5
[config.tuner]
kind = "random"
budget = 4
[[axes]]
key = "tuner.random.include_initial"
values = [true, false]
TOML
export TUNEBENCH="$BIN"   # scripts/slurm_sweep.sh runs $TUNEBENCH; sbatch exports it to the job

wait_job() {  # wait_job JOBID: until no task of it is queued or running (90 s at most)
  for _ in $(seq 1 450); do
    [ -z "$(squeue -h -j "$1" 2> /dev/null)" ] && return 0
    sleep 0.2
  done
  die "job $1 did not finish"
}
submit() {  # submit ARRAY OUT [sweep flags...]: prints the job id
  local array="$1" out="$2"; shift 2
  sbatch --parsable --array="$array" --cpus-per-task=1 --chdir="$WORK" \
    --output="$WORK/slurm-%A_%a.out" "$SRC/scripts/slurm_sweep.sh" "$WORK/study.toml" "$out" "$@"
}

# 1. --array=0-3, with task 2 held inside its first run (another process holds that run's lock)
#    so that it is surely running when it is killed; then resubmitted alone with --shard 2/4.
first_run=$("$BIN" sweep "$WORK/study.toml" --dry-run --shard 2/4 | awk 'NR == 2 {print $2}')
mkdir -p "$WORK/a/.locks"
LOCK="$WORK/a/.locks/run-$first_run.lock"
# The holder is one process (the subshell execs sleep, keeping the locked descriptor), so
# killing it by its pid releases the lock; its output goes nowhere so no pipe is held open.
( exec 9> "$LOCK" && flock 9 && exec sleep 300 ) > /dev/null 2>&1 &
HOLDER=$!
for _ in $(seq 1 50); do flock -n "$LOCK" true 2> /dev/null || break; sleep 0.1; done
flock -n "$LOCK" true 2> /dev/null && die "could not hold the lock of run $first_run"
JOB=$(submit 0-3 "$WORK/a") || die "sbatch failed"
for _ in $(seq 1 300); do
  [ "$(squeue -h -j "${JOB}_2" -o %T 2> /dev/null)" = "RUNNING" ] && break
  sleep 0.2
done
check "task 2 is running" test "$(squeue -h -j "${JOB}_2" -o %T 2> /dev/null)" = "RUNNING"
sleep 1
scancel "${JOB}_2"
wait_job "$JOB"
kill "$HOLDER" 2> /dev/null
wait "$HOLDER" 2> /dev/null
HOLDER=""
complete=$(grep -l '"status": "complete"' "$WORK"/a/runs/*/manifest.json 2> /dev/null | wc -l)
check "the killed task left its runs undone (6 of 8 complete)" test "$complete" -eq 6
"$BIN" merge "$WORK/a" > /dev/null 2> "$WORK/merge_early.err"
check "merge of the incomplete sweep exits 3" test $? -eq 3
JOB2=$(submit 2 "$WORK/a" --shard 2/4) || die "sbatch failed"
wait_job "$JOB2"
check "resubmitted task ran its shard" grep -q "shard 2/4: 2 runs, 0 already complete, 2 run" "$WORK/slurm-${JOB2}_2.out"

# 2. --array=1-4: SLURM_ARRAY_TASK_MIN = 1, shards 0..3 of 4.
JOB3=$(submit 1-4 "$WORK/b") || die "sbatch failed"
wait_job "$JOB3"
for t in 1 2 3 4; do
  check "array 1-4 task $t ran shard $((t - 1))/4" grep -q "shard $((t - 1))/4: 2 runs" "$WORK/slurm-${JOB3}_$t.out"
done

# 3. Merged results equal a local sweep's, byte for byte.
"$BIN" sweep "$WORK/study.toml" --out "$WORK/local" --threads 2 > /dev/null 2>&1 || die "local sweep failed"
for d in a b local; do
  "$BIN" merge "$WORK/$d" > "$WORK/merge_$d.txt" 2>&1
  check "merge $d exits 0" test $? -eq 0
done
for f in experiments.csv iterations.csv runs.csv; do
  check "--array=0-3 (killed, resubmitted) $f identical to local" cmp -s "$WORK/a/$f" "$WORK/local/$f"
  check "--array=1-4 $f identical to local" cmp -s "$WORK/b/$f" "$WORK/local/$f"
done
check "8 runs merged" test "$(tail -n +2 "$WORK/local/runs.csv" | wc -l)" -eq 8

echo "slurm: $pass passed, $fail failed"
if [ "$fail" -ne 0 ]; then die "$fail checks failed"; fi
exit 0

#!/usr/bin/env bash
# The real Slurm test: a one-node Slurm cluster (Debian's slurm-wlm and munge, as root) runs
# the README's array job, then an array cancelled mid-way and resubmitted; each result is
# checked row for row against one unsharded run.
#
# Usage: bash tests/cluster/run.sh        (from `make cluster-test`; needs root)
#
#   1. munged with a fresh key and slurmctld + slurmd with a generated slurm.conf, all under
#      one temporary directory (nothing in /etc is read or changed); waits until the node is
#      idle.
#   2. One unsharded run of tests/cluster/study.json (the reference).
#   3. sbatch tests/cluster/sweep.sh (`--array=0-3 --cpus-per-task=1`, `ridesweep run STUDY
#      --out DIR --shard auto --resume`); waits; checks DIR row for row against the reference
#      (tests/cluster/check.py) and `ridesweep status DIR` (complete).
#   4. The same array into a fresh directory, `scancel` once some parts but not all exist (Slurm
#      sends SIGTERM, then SIGKILL after KillWait), the same array resubmitted; the same checks.
#
# Whatever happens, the exit trap cancels the jobs, stops the daemons and removes the temporary
# directory (after printing the daemons' and jobs' logs when a step failed).
# Environment: RIDESWEEP_BIN (default target/debug/ridesweep), PY (default .venv/bin/python),
# RIDESWEEP_SLURM_PORT (slurmctld's port, default 6817; slurmd takes the next one),
# RIDESWEEP_CLUSTER_TMP (where the temporary directory goes, default /tmp).
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$(pwd)

BIN=${RIDESWEEP_BIN:-target/debug/ridesweep}
PY=${PY:-.venv/bin/python}
STUDY=tests/cluster/study.json
ROWS_PER_PART=10
PORT=${RIDESWEEP_SLURM_PORT:-6817}
# Seconds to wait for the node to come up and for each array job to finish.
UP_TIMEOUT_S=60
JOB_TIMEOUT_S=600

T0=$(date +%s)
log() { echo "cluster-test [$(($(date +%s) - T0)) s]: $*" >&2; }
die() {
  log "FAILED: $*"
  exit 1
}

# --- Prerequisites -------------------------------------------------------------------------
# The daemons live in /usr/sbin, which a non-login root shell may not have on its PATH.
export PATH="$PATH:/usr/sbin:/sbin"
if [ "$(id -u)" -ne 0 ]; then
  die "needs root (slurmd starts the jobs, SlurmUser=root); run \`sudo make cluster-test\`"
fi
bash tests/setup/ensure-debian-packages.sh slurmctld slurm-wlm munge
for cmd in slurmctld slurmd munged sbatch squeue sinfo scancel scontrol; do
  command -v "$cmd" >/dev/null || die "\`$cmd\` is missing; install: apt-get install -y slurm-wlm munge"
done
[ -x "$BIN" ] || die "$BIN is missing; build it first: cargo build --bin ridesweep"
[ -x "$PY" ] || die "$PY is missing; create the venv first: make venv"
"$PY" -c 'import pyarrow' 2>/dev/null || die "$PY has no pyarrow; run: make venv"
for p in "$PORT" "$((PORT + 1))"; do
  if (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null; then
    die "port $p is in use (another Slurm?); set RIDESWEEP_SLURM_PORT to a free port pair"
  fi
done

WORK=$(mktemp -d "${RIDESWEEP_CLUSTER_TMP:-/tmp}/ridesweep-cluster.XXXXXX")
# Every daemon is started with this variable, so the exit trap can find any process of this
# cluster (slurmstepd inherits slurmd's environment) and no other.
MARK="RIDESWEEP_CLUSTER_TEST=$WORK"
PIDS=()
OK=0

# Processes started for this cluster: the daemons and their children carry $MARK in their
# environment; the jobs' ridesweep processes have $WORK in their command line.
our_processes() {
  local d pid
  for d in /proc/[0-9]*; do
    pid=${d#/proc/}
    [ "$pid" = "$$" ] && continue
    if { tr '\0' '\n' <"$d/environ" | grep -qxF "$MARK"; } 2>/dev/null ||
      { tr '\0' ' ' <"$d/cmdline" | grep -qF "$WORK/"; } 2>/dev/null; then
      echo "$pid"
    fi
  done
}

cleanup() {
  local rc=$?
  set +e
  trap - EXIT INT TERM
  if [ "$OK" -ne 1 ]; then
    for f in "$WORK"/log/*; do
      [ -f "$f" ] || continue
      echo "----- $(basename "$f") (last 40 lines) -----" >&2
      tail -n 40 "$f" >&2
    done
  fi
  if [ -n "${SLURM_CONF:-}" ] && [ -f "$SLURM_CONF" ]; then
    scancel --quiet --user=root 2>/dev/null
    for _ in $(seq 1 30); do
      [ -z "$(squeue -h -o %i 2>/dev/null)" ] && break
      sleep 1
    done
  fi
  for ((i = ${#PIDS[@]} - 1; i >= 0; i--)); do
    kill -TERM "${PIDS[i]}" 2>/dev/null
  done
  for _ in $(seq 1 50); do
    alive=0
    for pid in "${PIDS[@]}"; do kill -0 "$pid" 2>/dev/null && alive=1; done
    [ "$alive" -eq 0 ] && break
    sleep 0.2
  done
  left=$(our_processes)
  if [ -n "$left" ]; then
    log "killing leftover processes of this cluster: $(echo $left)"
    kill -KILL $left 2>/dev/null
  fi
  wait 2>/dev/null
  rm -rf "$WORK"
  if [ "$rc" -eq 0 ] && [ "$OK" -eq 1 ]; then
    log "passed; cluster stopped, $WORK removed"
  else
    log "failed (exit $rc); cluster stopped, $WORK removed"
  fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# --- The cluster ---------------------------------------------------------------------------
mkdir -p "$WORK"/{munge,state,spool,run,log,results}
chmod 700 "$WORK/munge"
HOST=$(hostname -s)
CPUS=$(nproc)
MEM_MB=$(awk '/^MemTotal:/ { print int($2 / 1024) }' /proc/meminfo)
log "one-node cluster on $HOST: $CPUS CPUs, $MEM_MB MB, ports $PORT/$((PORT + 1)), in $WORK"

dd if=/dev/urandom of="$WORK/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$WORK/munge/munge.key"
env "$MARK" munged --foreground --force \
  --key-file="$WORK/munge/munge.key" --socket="$WORK/munge/munge.socket" \
  --pid-file="$WORK/munge/munged.pid" --seed-file="$WORK/munge/munged.seed" \
  --log-file="$WORK/log/munged.log" >"$WORK/log/munged.out" 2>&1 &
PIDS+=($!)
for _ in $(seq 1 50); do
  [ -S "$WORK/munge/munge.socket" ] && break
  sleep 0.1
done
[ -S "$WORK/munge/munge.socket" ] || die "munged did not start (see munged.log)"

: >"$WORK/plugstack.conf"
cat >"$WORK/slurm.conf" <<EOF
# Generated by tests/cluster/run.sh: a one-node cluster for the ridesweep Slurm test.
ClusterName=ridesweep-test
SlurmctldHost=$HOST(127.0.0.1)
SlurmctldPort=$PORT
SlurmdPort=$((PORT + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$WORK/munge/munge.socket
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
PlugStackConfig=$WORK/plugstack.conf
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/run/slurmctld.pid
SlurmdPidFile=$WORK/run/slurmd.pid
SlurmctldLogFile=$WORK/log/slurmctld.log
SlurmdLogFile=$WORK/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ReturnToService=2
# Seconds between SIGTERM and SIGKILL when a job is cancelled.
KillWait=10
MinJobAge=600
NodeName=$HOST NodeAddr=127.0.0.1 CPUs=$CPUS RealMemory=$MEM_MB State=UNKNOWN
PartitionName=test Nodes=$HOST Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$WORK/slurm.conf"

env "$MARK" slurmctld -D -c >"$WORK/log/slurmctld.out" 2>&1 &
PIDS+=($!)
env "$MARK" slurmd -D >"$WORK/log/slurmd.out" 2>&1 &
PIDS+=($!)

deadline=$(($(date +%s) + UP_TIMEOUT_S))
state=""
while [ "$(date +%s)" -lt "$deadline" ]; do
  state=$(sinfo -h -N -n "$HOST" -o %t 2>/dev/null || true)
  [ "$state" = "idle" ] && break
  for pid in "${PIDS[@]}"; do
    kill -0 "$pid" 2>/dev/null || die "a daemon exited during start-up (see the logs below)"
  done
  sleep 0.5
done
[ "$state" = "idle" ] || die "node $HOST is not idle after $UP_TIMEOUT_S s (state: ${state:-none})"
log "node $HOST is idle: $(sinfo -h -o '%P %a %D %t %C' | head -1) (partition avail nodes state CPUs A/I/O/T)"

# --- The reference: one unsharded run ------------------------------------------------------
REF="$WORK/results/reference"
"$BIN" run "$STUDY" --out "$REF" --rows-per-part "$ROWS_PER_PART" --quiet
TOTAL=$(
  "$PY" -c 'import json,sys; print(json.load(open(sys.argv[1]))["runs"]["total"])' "$REF/manifest.json"
)
PARTS=$(((TOTAL + ROWS_PER_PART - 1) / ROWS_PER_PART))
log "reference: $TOTAL runs in $PARTS parts, unsharded, $(($(date +%s) - T0)) s since start"

# --- Helpers for the array jobs ------------------------------------------------------------
# submit OUT: submits the array job writing into OUT; prints the job id.
submit() {
  RIDESWEEP_BIN="$ROOT/$BIN" STUDY="$ROOT/$STUDY" OUT="$1" ROWS_PER_PART="$ROWS_PER_PART" \
    sbatch --parsable --chdir="$ROOT" --output="$WORK/log/job-%A_%a.out" tests/cluster/sweep.sh
}

# wait_job ID: waits until no task of the array job is pending or running.
wait_job() {
  local deadline=$(($(date +%s) + JOB_TIMEOUT_S))
  while [ -n "$(squeue -h -j "$1" -o %i 2>/dev/null)" ]; do
    [ "$(date +%s)" -lt "$deadline" ] || die "job $1 still runs after $JOB_TIMEOUT_S s"
    sleep 0.5
  done
}

# task_states ID: one line per array task record: task id (or range, for tasks cancelled while
# pending), state, exit code (the process's exit status:the signal that ended it).
task_states() {
  scontrol -o show job "$1" | awk '{
    for (i = 1; i <= NF; i++) { split($i, kv, "="); v[kv[1]] = substr($i, length(kv[1]) + 2) }
    print v["ArrayTaskId"], v["JobState"], v["ExitCode"]
  }' | sort -n
}

committed_parts() { find "$1/summary" -maxdepth 1 -name 'part-*.parquet' 2>/dev/null | wc -l; }

# check OUT: row for row against the reference, and `ridesweep status` says complete.
check() {
  "$PY" tests/cluster/check.py "$REF" "$1" || die "$1 differs from the unsharded run"
  local out rc=0
  out=$("$BIN" status "$1") || rc=$?
  echo "$out" >&2
  [ "$rc" -eq 0 ] || die "ridesweep status $1 exited $rc (incomplete)"
  echo "$out" | grep -q "^total $TOTAL  done $TOTAL  ok $TOTAL  failed 0  missing 0 " ||
    die "ridesweep status $1 does not report $TOTAL of $TOTAL runs done"
  [ "$(echo "$out" | grep -c ', complete, ')" -eq 4 ] || die "ridesweep status $1: not 4 complete shares"
  echo "$out" | grep -q incomplete && die "ridesweep status $1 lists an incomplete share"
  return 0
}

# --- 1. The README's array job -------------------------------------------------------------
OUT1="$WORK/results/array"
JOB=$(submit "$OUT1")
log "array job $JOB submitted (4 tasks, 1 CPU each) into $OUT1"
wait_job "$JOB"
states=$(task_states "$JOB")
log "array job $JOB finished; task state exit-code:"
echo "$states" | sed 's/^/    /' >&2
[ "$(echo "$states" | grep -c ' COMPLETED 0:0$')" -eq 4 ] || die "not every task of job $JOB completed with exit 0"
check "$OUT1"
log "array job: identical to the unsharded run, status complete"

# --- 2. Cancelled mid-way, resubmitted -----------------------------------------------------
OUT2="$WORK/results/cancelled"
JOB=$(submit "$OUT2")
log "array job $JOB submitted into $OUT2; cancelling it once some parts exist"
deadline=$(($(date +%s) + JOB_TIMEOUT_S))
while [ "$(committed_parts "$OUT2")" -lt 3 ]; do
  [ "$(date +%s)" -lt "$deadline" ] || die "no parts in $OUT2 after $JOB_TIMEOUT_S s"
  [ -n "$(squeue -h -j "$JOB" -o %i)" ] || die "job $JOB ended before it could be cancelled"
  sleep 0.2
done
running=$(squeue -h -j "$JOB" -t RUNNING -o %K | sort -n | xargs)
log "$(committed_parts "$OUT2") of $PARTS parts committed; scancel $JOB (running tasks: $running)"
scancel "$JOB"
wait_job "$JOB"
states=$(task_states "$JOB")
after=$(committed_parts "$OUT2")
log "job $JOB cancelled; $after of $PARTS parts committed; task state exit-code:"
echo "$states" | sed 's/^/    /' >&2
[ "$after" -lt "$PARTS" ] || die "every part was done before the cancel took effect; the study is too small"
[ "$(echo "$states" | grep -c ' CANCELLED ')" -ge 1 ] || die "no task of job $JOB was cancelled"
# A task running at the cancel must have stopped on SIGTERM by itself (exit code 143, no signal),
# before SIGKILL, and printed its --resume command.
for t in $running; do
  echo "$states" | grep -q "^$t CANCELLED 143:0$" ||
    die "task $t was running at the cancel but did not exit with 143 on SIGTERM"
  f="$WORK/log/job-${JOB}_$t.out"
  if grep -q -- "--resume" "$f"; then
    log "task $t (running at the cancel) stopped on SIGTERM: $(grep -- '--resume' "$f" | tail -1)"
  else
    die "task $t was running at the cancel but printed no --resume command (see $(basename "$f"))"
  fi
done
"$BIN" status "$OUT2" >&2 || true

JOB=$(submit "$OUT2")
log "array job $JOB resubmitted into $OUT2 (--resume)"
wait_job "$JOB"
states=$(task_states "$JOB")
log "array job $JOB finished; task state exit-code:"
echo "$states" | sed 's/^/    /' >&2
[ "$(echo "$states" | grep -c ' COMPLETED 0:0$')" -eq 4 ] || die "not every task of job $JOB completed with exit 0"
check "$OUT2"
log "cancelled and resubmitted array: identical to the unsharded run, status complete"

OK=1

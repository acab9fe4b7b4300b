#!/usr/bin/env bash
# make slurm-test: one simulated event through a real single-node SLURM cluster.
#
# Stands up munged, slurmctld and slurmd on 127.0.0.1 (Debian's slurm-wlm and munge, installed
# with apt-get when missing; needs root), with slurm.conf, key, state and logs under one temp
# dir; runs the smoke config (.test/config-smoke.yaml) once locally (default profile) and once
# through workflow/profiles/slurm; compares cm_offsets.csv byte for byte; stops exactly the
# daemons it started (by PID) on any exit. The last line says how many jobs went through SLURM
# and whether the two cm_offsets.csv are identical.
#
#   .test/slurm/run.sh            # or: make slurm-test
#   KEEP=1 .test/slurm/run.sh     # keep the temp dir (logs, both results trees) on success too
#   .test/slurm/run.sh -- CMD...  # instead of the comparison, run CMD against the test cluster
#                                 # (SLURM_CONF exported), e.g. to time another profile
set -uo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
PY="$REPO/.venv/bin/python"
SNAKEMAKE="$REPO/.venv/bin/snakemake"

RESULT=""          # the verdict printed as the last line
DAEMON_PIDS=()     # in start order: munged, slurmctld, slurmd
TMP=""
RUN_CONF=/run/slurm/conf/slurm.conf
RUN_CONF_MADE=()   # the link and the directories made for it, newest last

verdict() { RESULT="slurm-test: $*"; }
log() { echo "slurm-test: $*" >&2; }

stop_daemons() {
    # Our cluster runs only our jobs: cancel whatever is left, then stop the daemons we started,
    # newest first (slurmd, slurmctld, munged), each by its PID.
    if [ "${#DAEMON_PIDS[@]}" -gt 1 ] && [ -n "${SLURM_CONF:-}" ]; then
        local left
        left="$(squeue -h -o %i 2>/dev/null)"
        if [ -n "$left" ]; then
            log "cancelling leftover jobs: $(echo $left)"
            scancel $left 2>/dev/null
            for _ in $(seq 20); do [ -z "$(squeue -h -o %i 2>/dev/null)" ] && break; sleep 0.5; done
        fi
    fi
    local i pid
    for ((i = ${#DAEMON_PIDS[@]} - 1; i >= 0; i--)); do
        pid="${DAEMON_PIDS[$i]}"
        kill -TERM "$pid" 2>/dev/null || continue
        for _ in $(seq 40); do kill -0 "$pid" 2>/dev/null || break; sleep 0.25; done
        if kill -0 "$pid" 2>/dev/null; then
            log "PID $pid did not stop within 10 s; sending KILL"
            kill -KILL "$pid" 2>/dev/null
        fi
        wait "$pid" 2>/dev/null
    done
    DAEMON_PIDS=()
}

unlink_run_conf() {
    local i p
    for ((i = ${#RUN_CONF_MADE[@]} - 1; i >= 0; i--)); do
        p="${RUN_CONF_MADE[$i]}"
        if [ -L "$p" ]; then rm -f "$p"; else rmdir "$p" 2>/dev/null; fi
    done
    RUN_CONF_MADE=()
}

on_exit() {
    local rc=$?
    stop_daemons
    unlink_run_conf
    if [ -n "$TMP" ] && [ -d "$TMP" ]; then
        if [ "${KEEP:-0}" = 1 ] || [ "$rc" -ne 0 ]; then
            log "logs and results kept in $TMP"
        else
            rm -rf "$TMP"
        fi
    fi
    [ -n "$RESULT" ] || RESULT="slurm-test: FAILED (exit $rc before a verdict)"
    echo "$RESULT"
    exit "$rc"
}
trap on_exit EXIT
trap 'verdict "FAILED: interrupted"; exit 130' INT TERM

fail() { verdict "FAILED: $*"; exit 1; }

# --- 1. SLURM and munge from Debian when missing -------------------------------------------------
[ -x "$SNAKEMAKE" ] || fail "$SNAKEMAKE missing (make venv)"
need_install=0
for cmd in munged munge slurmctld slurmd sbatch squeue scontrol scancel; do
    command -v "$cmd" >/dev/null 2>&1 || need_install=1
done
if [ "$need_install" = 1 ]; then
    [ "$(id -u)" = 0 ] || fail "slurm-wlm and munge are not installed and we are not root (apt-get needs root)"
    log "installing slurm-wlm and munge with apt-get"
    apt-get update >/dev/null || fail "apt-get update failed"
    DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends slurm-wlm munge >/dev/null \
        || fail "apt-get install slurm-wlm munge failed"
fi
[ "$(id -u)" = 0 ] || fail "slurmd must run as root here (it starts the job steps for the root user)"

# --- 2. A private cluster configuration under one temp dir ---------------------------------------
TMP="$(mktemp -d /tmp/cmoffset-slurm.XXXXXX)"
chmod 755 "$TMP"                      # munged requires world-x on the socket's directory path
mkdir -m 755 "$TMP/munge"             # socket
mkdir -m 700 "$TMP/munge-key"         # key, seed, pid, log (private)
mkdir -p "$TMP/state" "$TMP/spool" "$TMP/log" "$TMP/local" "$TMP/slurm"
dd if=/dev/urandom of="$TMP/munge-key/munge.key" bs=1024 count=1 2>/dev/null
chmod 400 "$TMP/munge-key/munge.key"

free_port() { "$PY" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
CTLD_PORT="$(free_port)"
SLURMD_PORT="$(free_port)"
[ "$CTLD_PORT" != "$SLURMD_PORT" ] || SLURMD_PORT="$(free_port)"

# The node's hardware as slurmd itself detects it (a configured RealMemory above the detected
# one would make slurmctld drain the node), under the name localhost.
NODE_HW="$(slurmd -C | head -1 | tr ' ' '\n' | grep -E '^(CPUs|Boards|SocketsPerBoard|CoresPerSocket|ThreadsPerCore|RealMemory)=' | tr '\n' ' ')"
[ -n "$NODE_HW" ] || fail "slurmd -C reported no hardware"

export SLURM_CONF="$TMP/slurm.conf"
cat > "$SLURM_CONF" <<EOF
# Single-node test cluster of cmoffset (.test/slurm/run.sh): loopback only, no accounting.
ClusterName=cmoffset-test
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
# Every daemon binds to its configured address (127.0.0.1), not to all interfaces.
CommunicationParameters=NoCtldInAddrAny,NoInAddrAny
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$TMP/munge/munge.socket.2
StateSaveLocation=$TMP/state
SlurmdSpoolDir=$TMP/spool
SlurmctldPidFile=$TMP/slurmctld.pid
SlurmdPidFile=$TMP/slurmd.pid
SlurmctldLogFile=$TMP/log/slurmctld.log
SlurmdLogFile=$TMP/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
# Memory limits enforced, as on a production cluster: every second slurmstepd sums the RSS of a
# step's processes (the job step's snakemake included) and kills the step above its --mem.
# Summed RSS counts shared pages once per process, so it is at least what a cgroup would charge.
JobAcctGatherType=jobacct_gather/linux
JobAcctGatherFrequency=task=1
JobAcctGatherParams=OverMemoryKill
AccountingStorageType=accounting_storage/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
MpiDefault=none
ReturnToService=2
# Finished jobs stay visible to squeue for 300 s (the SLURM default, stated here because the
# workflow's status checks use squeue, which must see a job after it ends).
MinJobAge=300
NodeName=localhost NodeAddr=127.0.0.1 NodeHostname=localhost $NODE_HW State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF

# SLURM commands inside a job must find the config without SLURM_CONF: the plugin's job step runs
# srun with every SLURM_* variable removed, as on a cluster whose config is in a standard place.
# The client library looks in /etc/slurm/slurm.conf, then in /run/slurm/conf/slurm.conf (where a
# configless slurmd keeps its copy): link the second to ours, only if neither exists, and remove
# the link on exit.
[ ! -e /etc/slurm/slurm.conf ] || fail "/etc/slurm/slurm.conf exists: this machine has a SLURM cluster configuration of its own"
if [ -L "$RUN_CONF" ] && [ ! -e "$RUN_CONF" ] && [[ "$(readlink "$RUN_CONF")" == /tmp/cmoffset-slurm.* ]]; then
    rm -f "$RUN_CONF"   # left by a run of this script that was killed
fi
[ ! -e "$RUN_CONF" ] || fail "$RUN_CONF exists: a configless slurmd runs on this machine"
for d in /run/slurm /run/slurm/conf; do
    [ -d "$d" ] || { mkdir -m 755 "$d" && RUN_CONF_MADE+=("$d"); } || fail "cannot create $d"
done
ln -s "$SLURM_CONF" "$RUN_CONF" && RUN_CONF_MADE+=("$RUN_CONF") || fail "cannot link $RUN_CONF"

# --- 3. Daemons, each in the foreground of a background job so that $! is its PID -----------------
munged -F --socket="$TMP/munge/munge.socket.2" --key-file="$TMP/munge-key/munge.key" \
    --pid-file="$TMP/munge-key/munged.pid" --seed-file="$TMP/munge-key/munged.seed" \
    --log-file="$TMP/log/munged.log" > "$TMP/log/munged.out" 2>&1 &
DAEMON_PIDS+=($!)
for _ in $(seq 40); do [ -S "$TMP/munge/munge.socket.2" ] && break; sleep 0.25; done
munge -S "$TMP/munge/munge.socket.2" -n | unmunge -S "$TMP/munge/munge.socket.2" >/dev/null 2>&1 \
    || fail "munged did not come up (see $TMP/log/munged.out)"

slurmctld -D -f "$SLURM_CONF" > "$TMP/log/slurmctld.out" 2>&1 &
DAEMON_PIDS+=($!)
for _ in $(seq 40); do scontrol ping 2>/dev/null | grep -q UP && break; sleep 0.25; done
scontrol ping 2>/dev/null | grep -q UP || fail "slurmctld did not come up (see $TMP/log/slurmctld.log)"

slurmd -D -N localhost -f "$SLURM_CONF" > "$TMP/log/slurmd.out" 2>&1 &
DAEMON_PIDS+=($!)
for _ in $(seq 60); do
    state="$(sinfo -h -n localhost -o %T 2>/dev/null)"
    [ "$state" = idle ] && break
    sleep 0.5
done
[ "$state" = idle ] || fail "node localhost is '$state', not idle (see $TMP/log/slurmd.log)"
log "cluster up: munged, slurmctld (port $CTLD_PORT), slurmd (port $SLURMD_PORT) on 127.0.0.1; PIDs ${DAEMON_PIDS[*]}"

if [ "${1:-}" = "--" ]; then
    shift
    t0=$SECONDS
    "$@"
    rc=$?
    n_jobs="$(grep -c '_slurm_rpc_submit_batch_job: JobId=' "$TMP/log/slurmctld.log")"
    KEEP=1
    verdict "command exited $rc after $((SECONDS - t0)) s, $n_jobs jobs through SLURM (logs in $TMP)"
    exit "$rc"
fi

# --- 4. The same one-event configuration, locally and through SLURM ------------------------------
# Both runs use one frozen copy of the working tree (tracked and untracked, not ignored files),
# taken now, so that edits made while the test runs cannot make the two runs differ; the copy's
# src/ comes first on PYTHONPATH (ahead of the editable install), for the jobs and notebook
# kernels too (sbatch passes the environment on).
CODE="$TMP/code"
mkdir -p "$CODE"
(cd "$REPO" && git ls-files -co --exclude-standard -z | tar --null --ignore-failed-read -T - -cf - 2>/dev/null) | tar -xf - -C "$CODE" \
    || fail "could not copy the working tree to $CODE"
export PYTHONPATH="$CODE/src${PYTHONPATH:+:$PYTHONPATH}"
log "code under test: $(cd "$REPO" && git rev-parse --short HEAD)$(cd "$REPO" && git diff --quiet HEAD -- . || echo ' + uncommitted changes'), copied to $CODE"

run_workflow() {  # $1: local|slurm, $2: profile dir
    local where="$TMP/$1"
    "$SNAKEMAKE" --snakefile "$CODE/Snakefile" --directory "$where" --profile "$2" \
        --configfile "$CODE/.test/config-smoke.yaml" --config results="$where/results" data_root="$where/data" \
        > "$where/snakemake.log" 2>&1
}

t0=$SECONDS
run_workflow local "$CODE/workflow/profiles/default" || fail "local run failed (see $TMP/local/snakemake.log)"
t_local=$((SECONDS - t0))
log "local run: ${t_local} s"

t0=$SECONDS
# No partition or account from the caller's environment: the test cluster's default
# partition (debug) is what the profile falls back to.
(unset SBATCH_PARTITION SBATCH_ACCOUNT; run_workflow slurm "$CODE/workflow/profiles/slurm")
rc=$?
t_slurm=$((SECONDS - t0))
n_jobs="$(grep -c '_slurm_rpc_submit_batch_job: JobId=' "$TMP/log/slurmctld.log")"
[ "$rc" = 0 ] || fail "SLURM run failed after ${t_slurm} s with $n_jobs jobs submitted (see $TMP/slurm/snakemake.log)"
log "SLURM run: ${t_slurm} s, $n_jobs jobs"
# What each job asked for and used (finished jobs stay in slurmctld for MinJobAge).
scontrol -o show job > "$TMP/log/jobs.txt" 2>/dev/null
while read -r line; do
    field() { sed -n "s/.* $1=\([^ ]*\).*/\1/p" <<<" $line"; }
    log "  job $(field JobId) $(field Comment): $(field NumCPUs) cpu, $(field MinMemoryNode) mem, limit $(field TimeLimit), ran $(field RunTime), $(field JobState)"
done < "$TMP/log/jobs.txt"

# --- 5. Byte-for-byte comparison ------------------------------------------------------------------
a="$TMP/local/results/cm_offsets.csv"
b="$TMP/slurm/results/cm_offsets.csv"
[ -s "$a" ] && [ -s "$b" ] || fail "cm_offsets.csv missing from one of the runs"
if cmp -s "$a" "$b"; then
    verdict "$n_jobs jobs through SLURM, cm_offsets identical to the local run"
else
    diff "$a" "$b" >&2
    KEEP=1
    verdict "$n_jobs jobs through SLURM, cm_offsets DIFFER from the local run (kept in $TMP)"
    exit 1
fi

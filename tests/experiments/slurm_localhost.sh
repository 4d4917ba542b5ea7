#!/bin/bash
# A one-node Slurm cluster on localhost, for tests/experiments/test_sweep_slurm.cpp: starts munged,
# slurmctld and slurmd from a configuration written into WORK (SLURM_CONF), submits a 4-task
# array of SWEEP with experiments/slurm/sweep.sbatch, then the merge job with a dependency on it,
# and stops the daemons by pid. Fails (exit 1, with the daemons' logs) when Slurm cannot start.
#   slurm_localhost.sh WORK PROPRIO SWEEP SOURCE_DIR
set -uo pipefail
work=$1 proprio=$2 sweep=$3 src=$4
mkdir -p "$work"/{etc,state,spool,log,run,out}
pids=()
stop() {
  for f in "$work"/run/slurmd.pid "$work"/run/slurmctld.pid "$work"/run/munged.pid; do
    [ -s "$f" ] && kill "$(cat "$f")" 2>/dev/null
  done
  sleep 1
  for f in "$work"/run/slurmd.pid "$work"/run/slurmctld.pid "$work"/run/munged.pid; do
    [ -s "$f" ] && kill -9 "$(cat "$f")" 2>/dev/null
  done
  return 0
}
fail() {
  echo "slurm_localhost: $*" >&2
  for l in "$work"/log/*.log; do echo "--- $l" >&2; tail -20 "$l" >&2; done
  stop
  exit 1
}
trap stop EXIT

[ "$(id -u)" -eq 0 ] || fail "must run as root (slurmd runs jobs as their user)"
for tool in munged slurmctld slurmd sbatch sinfo; do
  command -v "$tool" > /dev/null || fail "$tool not found (scripts/setup.sh installs slurm-wlm and munge)"
done

# munge: a fresh key, its own socket, log, pid and seed files.
dd if=/dev/urandom of="$work/etc/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/etc/munge.key"
socket="$work/run/munge.sock"
munged --force --key-file="$work/etc/munge.key" --socket="$socket" \
  --log-file="$work/log/munged.log" --pid-file="$work/run/munged.pid" \
  --seed-file="$work/run/munge.seed" || fail "munged did not start"

port=$((20000 + RANDOM % 20000))
cat > "$work/etc/slurm.conf" <<CONF
ClusterName=proprio-test
SlurmctldHost=localhost
SlurmctldPort=$port
SlurmdPort=$((port + 1))
AuthType=auth/munge
AuthInfo=socket=$socket
CredType=cred/munge
SlurmUser=root
SlurmdUser=root
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/run/slurmctld.pid
SlurmdPidFile=$work/run/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
PlugStackConfig=$work/etc/plugstack.conf
NodeName=localhost NodeHostname=localhost NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF
: > "$work/etc/plugstack.conf"
export SLURM_CONF="$work/etc/slurm.conf"

slurmctld -c || fail "slurmctld did not start"
slurmd -N localhost || fail "slurmd did not start"
up=0
for _ in $(seq 1 60); do
  state=$(sinfo -h -n localhost -o %T 2> /dev/null | head -1)
  case "$state" in idle* | mixed* | allocated*) up=1; break ;; esac
  sleep 0.5
done
[ $up -eq 1 ] || fail "the node did not come up (state '$state')"

cd "$work/out" || fail "no $work/out"
export PROPRIO="$proprio"
jid=$(sbatch --parsable --wait --array=0-3 "$src/experiments/slurm/sweep.sbatch" "$sweep" "$work/out") ||
  fail "the array job failed: $(cat "$work"/out/proprio-sweep-*.out 2> /dev/null)"
jid=${jid%%;*}
sbatch --parsable --wait --dependency=afterok:"$jid" "$src/experiments/slurm/merge.sbatch" "$work/out" > /dev/null ||
  fail "the merge job failed: $(cat "$work"/out/proprio-sweep-merge-*.out 2> /dev/null)"
[ -s "$work/out/merged/results.csv" ] || fail "no merged results.csv"
echo "slurm_localhost: array job $jid and its merge ran"
exit 0

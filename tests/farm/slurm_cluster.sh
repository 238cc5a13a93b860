#!/usr/bin/env bash
# A single-node Slurm for the farm integration test, from Debian's slurmctld, slurmd,
# slurm-client and munge, all under one folder: its own munge key and socket, its own
# slurm.conf (one node on 127.0.0.1, SlurmUser root, proctrack/linuxproc, no accounting),
# fresh saved state. No systemd: the daemons are started by hand and stopped by PID.
#
#   source slurm_cluster.sh; cluster_start DIR; ...sbatch...; cluster_stop DIR
# cluster_start exports SLURM_CONF. Needs root (munged and slurmd run as root here).
set -euo pipefail

cluster_start() {
  local dir=$1
  rm -rf "$dir/state" "$dir/spool" "$dir/munge"  # no stale saved state from an earlier run
  mkdir -p "$dir/state" "$dir/spool" "$dir/munge"
  chmod 700 "$dir/munge"
  dd if=/dev/urandom of="$dir/munge/munge.key" bs=1024 count=1 status=none
  chmod 400 "$dir/munge/munge.key"
  munged --force --key-file="$dir/munge/munge.key" --socket="$dir/munge/munge.socket" \
    --pid-file="$dir/munge/munged.pid" --log-file="$dir/munge/munged.log" --seed-file="$dir/munge/munged.seed"
  # Ports above the usual 6817/6818, picked per run so two runs do not collide.
  local base=$((20000 + (RANDOM % 20000)))
  cat > "$dir/slurm.conf" <<CONF
ClusterName=probeforge
SlurmctldHost=localhost(127.0.0.1)
SlurmctldPort=$base
SlurmdPort=$((base + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munge.socket
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
MpiDefault=none
SchedulerType=sched/builtin
SchedulerParameters=batch_sched_delay=0
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/slurmctld.log
SlurmdLogFile=$dir/slurmd.log
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
MessageTimeout=30
NodeName=pfnode NodeAddr=127.0.0.1 CPUs=2 RealMemory=1000 State=UNKNOWN
PartitionName=pf Nodes=pfnode Default=YES MaxTime=INFINITE State=UP
CONF
  export SLURM_CONF=$dir/slurm.conf
  slurmctld -i
  slurmd -N pfnode
  local i
  for i in $(seq 100); do
    if sinfo -h -o %t 2>/dev/null | grep -qE '^(idle|mix|alloc)'; then return 0; fi
    sleep 0.2
  done
  echo "slurm did not come up; logs in $dir" >&2
  return 1
}

cluster_stop() {
  local dir=$1 f
  for f in "$dir/slurmd.pid" "$dir/slurmctld.pid" "$dir/munge/munged.pid"; do
    if [[ -f $f ]]; then kill "$(cat "$f")" 2>/dev/null || true; fi
  done
  for f in "$dir/slurmd.pid" "$dir/slurmctld.pid" "$dir/munge/munged.pid"; do
    local i
    for i in $(seq 50); do
      [[ -f $f ]] && kill -0 "$(cat "$f")" 2>/dev/null || break
      sleep 0.1
    done
  done
}

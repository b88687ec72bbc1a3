#!/usr/bin/env bash
# Starts a one-node Slurm on localhost for the Slurm example's test (ctest fixture setup): slurmctld and slurmd as
# root in the foreground (-D) behind nohup, auth and credentials off, no accounting, free ports, everything in DIR.
# Writes DIR/slurm.conf and DIR/env (SLURM_CONF for the clients); waits until the node is idle. Every client call
# has a timeout. Exit 0: up. Exit 77: no Slurm on this machine (the test then skips); under CI=true that is exit 1.
# Usage: tests/slurm/start_slurm.sh DIR
set -euo pipefail
dir=$1
unavailable() {
  echo "start_slurm: $1"
  [ "${CI:-}" = true ] && exit 1
  exit 77
}
for bin in slurmctld slurmd sinfo sbatch; do
  command -v "$bin" > /dev/null || unavailable "$bin is not installed (scripts/install_deps.sh installs slurm-wlm)"
done
[ "$(id -u)" -eq 0 ] || unavailable "slurmd needs root"
rm -rf "$dir"
mkdir -p "$dir/state" "$dir/spool" "$dir/log"

# A port nothing listens on (a refused connection), from a range above the usual services.
free_port() {
  local p
  for _ in $(seq 1 100); do
    p=$((20000 + RANDOM % 40000))
    if ! (exec 3<> "/dev/tcp/127.0.0.1/$p") 2> /dev/null; then echo "$p"; return; fi
  done
  echo "start_slurm: no free port" >&2
  exit 1
}
ctld_port=$(free_port)
slurmd_port=$(free_port)
[ "$ctld_port" != "$slurmd_port" ] || slurmd_port=$((slurmd_port + 1))
cpus=$(nproc)
memory_mb=$(( $(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 / 2 ))
cat > "$dir/slurm.conf" <<CONF
ClusterName=superncn-test
SlurmctldHost=localhost(127.0.0.1)
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
AuthType=auth/none
CredType=cred/none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
ReturnToService=2
MinJobAge=3600
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
NodeName=superncn-node NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$memory_mb State=UNKNOWN
PartitionName=test Nodes=superncn-node Default=YES MaxTime=INFINITE State=UP
CONF
echo "export SLURM_CONF=$dir/slurm.conf" > "$dir/env"
export SLURM_CONF=$dir/slurm.conf
nohup slurmctld -D -i -f "$SLURM_CONF" > "$dir/log/slurmctld.out" 2>&1 &
echo $! > "$dir/slurmctld.daemon_pid"
nohup slurmd -D -N superncn-node -f "$SLURM_CONF" > "$dir/log/slurmd.out" 2>&1 &
echo $! > "$dir/slurmd.daemon_pid"
for _ in $(seq 1 60); do
  state=$(timeout 5 sinfo -h -N -o '%T' 2> /dev/null || true)
  if [ "$state" = "idle" ]; then
    echo "start_slurm: node idle (slurmctld port $ctld_port, slurmd port $slurmd_port, $cpus CPUs)"
    exit 0
  fi
  sleep 0.5
done
echo "start_slurm: the node did not become idle in 30 s (state '${state:-none}'); logs:"
tail -20 "$dir/log/"*
exit 1

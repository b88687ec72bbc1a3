#!/usr/bin/env bash
# Stops the daemons that start_slurm.sh started (ctest fixture cleanup), by their PIDs, and removes DIR.
# Usage: tests/slurm/stop_slurm.sh DIR
set -uo pipefail
dir=$1
for daemon in slurmd slurmctld; do
  pid_file=$dir/$daemon.daemon_pid
  [ -f "$pid_file" ] || continue
  pid=$(cat "$pid_file")
  kill "$pid" 2> /dev/null
  for _ in $(seq 1 20); do kill -0 "$pid" 2> /dev/null || break; sleep 0.25; done
  kill -9 "$pid" 2> /dev/null
done
rm -rf "$dir"
exit 0

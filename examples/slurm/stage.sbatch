#!/usr/bin/env bash
# One task of a staged SuperNCN run under Slurm (submit.sh submits it): extract or match shard
# $SLURM_ARRAY_TASK_ID of NUM_SHARDS, or the import (no array). Arguments: STAGE NUM_SHARDS BINARY FLAGS...
#SBATCH --job-name=superncn
set -euo pipefail
stage=$1
shards=$2
binary=$3
shift 3
shard=()
if [ "$stage" != import ]; then
  shard=(--shard "${SLURM_ARRAY_TASK_ID}/${shards}")
fi
threads=(--num_threads "${SLURM_CPUS_PER_TASK:-1}")  # the task's CPUs, unless the flags pin it
for flag in "$@"; do
  [ "$flag" = --num_threads ] && threads=()
done
echo "superncn $stage ${shard[*]} on $(hostname), ${SLURM_CPUS_PER_TASK:-1} CPUs"
exec "$binary" --stage "$stage" "${shard[@]}" "${threads[@]}" "$@"

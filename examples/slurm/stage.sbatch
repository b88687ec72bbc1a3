#!/usr/bin/env bash
# One task of a staged SuperNCN run under Slurm (submit.sh submits it): extract, match or refine shard
# $SLURM_ARRAY_TASK_ID of NUM_SHARDS, or the import (no array). A refine task does nothing when the flags say
# --refine_keypoints 0. Arguments: STAGE NUM_SHARDS BINARY FLAGS...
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
if [ "$stage" = refine ]; then
  previous=
  for flag in "$@"; do
    if { [ "$previous" = --refine_keypoints ] && [ "$flag" = 0 ]; } || [ "$flag" = --refine_keypoints=0 ]; then
      echo "superncn refine: off (--refine_keypoints 0)"
      exit 0
    fi
    previous=$flag
  done
fi
exec "$binary" --stage "$stage" "${shard[@]}" "${threads[@]}" "$@"

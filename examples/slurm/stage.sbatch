#!/usr/bin/env bash
# One task of a staged SuperNCN run under Slurm (submit.sh submits it): extract or match shard
# $SLURM_ARRAY_TASK_ID of NUM_SHARDS, or the import (no array), which first runs the keypoint refinement over all
# the shards' matches unless the flags say --refine_keypoints 0. Arguments: STAGE NUM_SHARDS BINARY FLAGS...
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
if [ "$stage" = import ]; then
  refine=1
  previous=
  for flag in "$@"; do
    { [ "$previous" = --refine_keypoints ] && [ "$flag" = 0 ]; } && refine=0
    [ "$flag" = --refine_keypoints=0 ] && refine=0
    previous=$flag
  done
  # The refinement builds tracks from every pair, so it runs once, here, before the one database writer.
  [ "$refine" = 0 ] || "$binary" --stage refine "${threads[@]}" "$@"
fi
exec "$binary" --stage "$stage" "${shard[@]}" "${threads[@]}" "$@"

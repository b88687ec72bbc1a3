#!/usr/bin/env bash
# Matches a collection with SuperNCN on a Slurm cluster: a job array of N extract tasks, then (afterok) an array of
# N match tasks, then (afterok) the one import job, which writes the COLMAP database, verifies and optionally maps.
# Every task is superncn_colmap_match with --stage and --shard K/N; the features and matches files (one per shard)
# lie beside the database, so it must sit on a file system that every node sees.
#
# Usage: examples/slurm/submit.sh [--shards N] [--cpus C] [--mem MEM] [--partition P] [--time T] [--log_dir DIR]
#                                 [--binary PATH] [--wait] -- FLAGS OF superncn_colmap_match
#   e.g. examples/slurm/submit.sh --shards 16 --cpus 4 --mem 8G -- --database_path /shared/run/db.db \
#          --image_path /shared/images --pairing sequential --sequential_overlap 20 --reconstruct --output_path /shared/run/sparse
# --wait blocks until the import job ends and exits with its exit code, or 1 when a failed task kept the import from
# running. Prints the three job ids.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
shards=4
cpus=2
mem=8G
partition=""
time_limit=""
log_dir=""
binary=$(command -v superncn_colmap_match || true)
wait=0
while [ $# -gt 0 ]; do
  case $1 in
    --shards) shards=$2; shift 2 ;;
    --cpus) cpus=$2; shift 2 ;;
    --mem) mem=$2; shift 2 ;;
    --partition) partition=$2; shift 2 ;;
    --time) time_limit=$2; shift 2 ;;
    --log_dir) log_dir=$2; shift 2 ;;
    --binary) binary=$2; shift 2 ;;
    --wait) wait=1; shift ;;
    --) shift; break ;;
    *) echo "submit.sh: unknown option $1 (the matcher's flags go after --)" >&2; exit 2 ;;
  esac
done
[ -n "$binary" ] && [ -x "$binary" ] || { echo "submit.sh: superncn_colmap_match not found (pass --binary)" >&2; exit 2; }
[[ $shards =~ ^[1-9][0-9]*$ ]] || { echo "submit.sh: --shards must be a positive integer" >&2; exit 2; }
[ $# -gt 0 ] || { echo "submit.sh: no superncn_colmap_match flags after --" >&2; exit 2; }
log_dir=${log_dir:-$PWD/superncn-slurm-logs}
mkdir -p "$log_dir"
common=(--parsable --cpus-per-task="$cpus" --mem="$mem")
[ -n "$partition" ] && common+=(--partition="$partition")
[ -n "$time_limit" ] && common+=(--time="$time_limit")

extract=$(sbatch "${common[@]}" --job-name=superncn-extract --array=1-"$shards" \
  --output="$log_dir/extract-%a.log" "$here/stage.sbatch" extract "$shards" "$binary" "$@")
match=$(sbatch "${common[@]}" --job-name=superncn-match --array=1-"$shards" --dependency=afterok:"$extract" \
  --kill-on-invalid-dep=yes --output="$log_dir/match-%a.log" "$here/stage.sbatch" match "$shards" "$binary" "$@")
refine=$(sbatch "${common[@]}" --job-name=superncn-refine --array=1-"$shards" --dependency=afterok:"$match" \
  --kill-on-invalid-dep=yes --output="$log_dir/refine-%a.log" "$here/stage.sbatch" refine "$shards" "$binary" "$@")
import_flags=(--job-name=superncn-import --dependency=afterok:"$refine" --kill-on-invalid-dep=yes
              --output="$log_dir/import.log")
echo "submit.sh: extract $extract, match $match, refine $refine (logs in $log_dir)"
rm -f "$log_dir/import.log"  # its presence tells that the import ran
if [ "$wait" -eq 1 ]; then
  set +e
  sbatch "${common[@]}" "${import_flags[@]}" --wait "$here/stage.sbatch" import "$shards" "$binary" "$@"
  rc=$?
  # Slurm cancels the import when a task it depends on fails, and sbatch --wait then exits 0.
  if [ "$rc" -eq 0 ] && [ ! -f "$log_dir/import.log" ]; then
    echo "submit.sh: the import never ran: an extract, match or refine task failed (see $log_dir/extract-*.log," \
      "match-*.log and refine-*.log); fix it and submit again, which keeps what the tasks finished" >&2
    exit 1
  fi
  echo "submit.sh: import ended with exit code $rc"
  exit $rc
fi
import=$(sbatch "${common[@]}" "${import_flags[@]}" "$here/stage.sbatch" import "$shards" "$binary" "$@")
echo "submit.sh: import $import"

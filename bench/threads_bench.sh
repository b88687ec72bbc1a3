#!/usr/bin/env bash
# How the stages scale with threads (issue 35 lever 5): strecha_entry-P10's first VIEWS views (default 4) at the
# shipped defaults (1600 px, exhaustive pairs), `--stage extract`, `match` and `refine` each run alone with
# `--num_threads` 1 and then every core; per stage the wall seconds and the speed-up. Writes OUT_DIR/THREADS.md.
# Usage: bench/threads_bench.sh BUILD_DIR OUT_DIR [VIEWS]
set -euo pipefail
build=$1
out=$2
views=${3:-4}
data=$(cd "$(dirname "$0")/../../shared/data" && pwd)
match=$build/colmap_plugin/superncn_colmap_match
mkdir -p "$out"
rm -rf "$out/images"
mkdir -p "$out/images"
for f in $(ls "$data/train/multiview/strecha_entry-P10/images" | head -n "$views"); do
  ln -s "$data/train/multiview/strecha_entry-P10/images/$f" "$out/images/$f"
done
cores=$(nproc)
declare -A t
for threads in 1 "$cores"; do
  db=$out/db_$threads.db
  rm -f "$db" "$out"/db_"$threads".*
  for stage in extract match refine; do
    start=$(date +%s.%N)
    "$match" --database_path "$db" --image_path "$out/images" --num_threads "$threads" --stage "$stage" \
      > "$out/${stage}_$threads.log" 2>&1
    t[$stage,$threads]=$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')
  done
done
{
  echo "# Threads ($(date -u +%F), $cores cores)"
  echo
  echo "strecha_entry-P10, $views views (2048x1365) at the shipped defaults (1600 px), $((views * (views - 1) / 2))"
  echo "exhaustive pairs; each stage run alone; wall seconds (decode, model load and file writes included)."
  echo
  echo "| stage | 1 thread | $cores threads | speed-up |"
  echo "|---|---|---|---|"
  for stage in extract match refine; do
    awk -v s="$stage" -v a="${t[$stage,1]}" -v b="${t[$stage,$cores]}" \
      'BEGIN { printf "| %s | %.1f | %.1f | %.2fx |\n", s, a, b, a / b }'
  done
} > "$out/THREADS.md"
cat "$out/THREADS.md"

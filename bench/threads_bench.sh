#!/usr/bin/env bash
# How the stages scale with threads (issue 35 lever 5): strecha_entry-P10's first VIEWS views (default 4) of FOLDER
# (default images_2048: 2048x1365, so the network sees the shipped 1600 px; images: 1024x683) at the shipped defaults
# (exhaustive pairs), `--stage extract`, `match` and `refine` each run alone with
# `--num_threads` 1, then every core, then every core as as many workers of one thread each (`--workers`: images and
# pairs in parallel); per stage the wall seconds and the speed-ups. Writes OUT_DIR/THREADS.md.
# Usage: bench/threads_bench.sh BUILD_DIR OUT_DIR [VIEWS [FOLDER]]
set -euo pipefail
build=$1
out=$2
views=${3:-4}
folder=${4:-images_2048}
data=$(cd "$(dirname "$0")/../../shared/data" && pwd)
match=$build/colmap_plugin/superncn_colmap_match
mkdir -p "$out"
rm -rf "$out/images"
mkdir -p "$out/images"
for f in $(ls "$data/train/multiview/strecha_entry-P10/$folder" | head -n "$views"); do
  ln -s "$data/train/multiview/strecha_entry-P10/$folder/$f" "$out/images/$f"
done
cores=$(nproc)
declare -A t
for config in 1 "$cores" "w$cores"; do
  threads=${config#w}
  workers=1
  if [[ $config == w* ]]; then workers=$threads; fi
  db=$out/db_$config.db
  rm -f "$db" "$out"/db_"$config".*
  for stage in extract match refine; do
    start=$(date +%s.%N)
    "$match" --database_path "$db" --image_path "$out/images" --num_threads "$threads" --workers "$workers" \
      --stage "$stage" > "$out/${stage}_$config.log" 2>&1
    t[$stage,$config]=$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')
  done
done
{
  echo "# Threads ($(date -u +%F), $cores cores)"
  echo
  echo "strecha_entry-P10, $views views of $folder at the shipped defaults (at most 1600 px), $((views * (views - 1) / 2))"
  echo "exhaustive pairs; each stage run alone; wall seconds (decode, model load and file writes included). Workers:"
  echo "\`--workers $cores --num_threads $cores\`, $cores images or pairs at once on a thread each (the refine stage has"
  echo "no workers: its keypoints are solved on every thread)."
  echo
  echo "| stage | 1 thread | $cores threads | $cores workers x 1 thread | speed-up: threads / workers |"
  echo "|---|---|---|---|---|"
  for stage in extract match refine; do
    awk -v s="$stage" -v a="${t[$stage,1]}" -v b="${t[$stage,$cores]}" -v c="${t[$stage,w$cores]}" \
      'BEGIN { printf "| %s | %.1f | %.1f | %.1f | %.2fx / %.2fx |\n", s, a, b, c, a / b, a / c }'
  done
} > "$out/THREADS.md"
cat "$out/THREADS.md"

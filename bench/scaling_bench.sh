#!/usr/bin/env bash
# N-scaling of the staged pipeline (issue 23): N = 10, 20, 40, 80 photos (train/photos BSD100, 480x320), retrieval
# pairs (K = 5, so pairs grow as N K) through superncn_colmap_match; per N the extraction time per image, the match
# time per pair, the peak RSS of each stage (GNU time), and COLMAP's SIFT pipeline (feature_extractor +
# exhaustive_matcher) on the same images beside it. Then 1, 2 and 4 local shards of N = 40: wall time, and whether
# the database equals the one-process run's. Writes OUT_DIR/SCALING.md.
# Usage: bench/scaling_bench.sh BUILD_DIR OUT_DIR
set -euo pipefail
build=$1
out=$2
data=$(cd "$(dirname "$0")/../../shared/data" && pwd)
match=$build/colmap_plugin/superncn_colmap_match
mkdir -p "$out"
rss_mb() { awk '/Maximum resident set size/ {printf "%.0f", $6 / 1024}' "$1"; }
elapsed() { awk '/Elapsed \(wall clock\)/ {n = split($8, t, ":"); s = 0; for (i = 1; i <= n; i++) s = s * 60 + t[i]; printf "%.1f", s}' "$1"; }
report=$out/SCALING.md
{
  echo "# Staged pipeline: N-scaling ($(date -u +%F), $(nproc) cores)"
  echo
  echo "BSD100 photos at 480x320 (max_image_size 480), retrieval pairs K = 5, shipped defaults; COLMAP SIFT:"
  echo "feature_extractor + exhaustive_matcher (CPU, all cores) on the same images."
  echo
  echo "| N | pairs | extract s/image | match s/pair | peak RSS extract / match / import (MB) | SuperNCN total s | COLMAP SIFT exhaustive s (pairs) |"
  echo "|---|---|---|---|---|---|---|"
} > "$report"
for n in 10 20 40 80; do
  run=$out/n$n
  rm -rf "$run"
  mkdir -p "$run/images"
  for f in $(ls "$data/train/photos/sr_benchmarks/BSD100" | head -n "$n"); do
    ln -s "$data/train/photos/sr_benchmarks/BSD100/$f" "$run/images/$f"
  done
  flags=(--database_path "$run/db.db" --image_path "$run/images" --max_image_size 480 --pairing retrieval
         --num_neighbours 5 --skip_verification)
  for stage in extract match import; do
    /usr/bin/time -v "$match" "${flags[@]}" --stage "$stage" > "$run/$stage.log" 2> "$run/$stage.time"
  done
  pairs=$(grep -o 'pairs: *[0-9]*' "$run/match.log" | grep -o '[0-9]*$')
  t_extract=$(elapsed "$run/extract.time")
  t_match=$(elapsed "$run/match.time")
  t_import=$(elapsed "$run/import.time")
  mkdir -p "$run/sift"
  /usr/bin/time -v sh -c "colmap feature_extractor --database_path '$run/sift/db.db' --image_path '$run/images' \
      --SiftExtraction.use_gpu 0 > /dev/null 2>&1 && colmap exhaustive_matcher --database_path '$run/sift/db.db' \
      --SiftMatching.use_gpu 0 > /dev/null 2>&1" 2> "$run/sift.time"
  awk -v n="$n" -v p="$pairs" -v te="$t_extract" -v tm="$t_match" -v ti="$t_import" \
      -v re="$(rss_mb "$run/extract.time")" -v rm="$(rss_mb "$run/match.time")" -v ri="$(rss_mb "$run/import.time")" \
      -v ts="$(elapsed "$run/sift.time")" 'BEGIN {
        printf "| %d | %d | %.2f | %.2f | %s / %s / %s | %.0f | %.0f (%d) |\n", n, p, te / n, tm / p, re, rm, ri,
          te + tm + ti, ts, n * (n - 1) / 2 }' >> "$report"
done

{
  echo
  echo "Local shards, N = 40: each stage's shards run side by side, --num_threads 1 each; the one-process run also"
  echo "with --num_threads 1 (so the outputs can be equal)."
  echo
  echo "| shards | wall s (extract + match + import) | database equals the one-process run's |"
  echo "|---|---|---|"
} >> "$report"
dump() {
  sqlite3 "$1" "SELECT i.name, hex(k.data) FROM keypoints k JOIN images i USING (image_id) ORDER BY i.name;
                SELECT pair_id, hex(data) FROM matches ORDER BY pair_id;"
}
for shards in 1 2 4; do
  run=$out/shards$shards
  rm -rf "$run"
  mkdir -p "$run"
  flags=(--database_path "$run/db.db" --image_path "$out/n40/images" --max_image_size 480 --pairing retrieval
         --num_neighbours 5 --skip_verification --num_threads 1)
  start=$(date +%s.%N)
  for stage in extract match; do
    pids=()
    for k in $(seq 1 "$shards"); do
      shard=()
      [ "$shards" -gt 1 ] && shard=(--shard "$k/$shards")
      "$match" "${flags[@]}" --stage "$stage" "${shard[@]}" > "$run/$stage-$k.log" 2>&1 &
      pids+=($!)
    done
    for p in "${pids[@]}"; do wait "$p"; done
  done
  "$match" "${flags[@]}" --stage import > "$run/import.log" 2>&1
  wall=$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { print b - a }')
  dump "$run/db.db" > "$run/dump.txt"
  same=$(cmp -s "$out/shards1/dump.txt" "$run/dump.txt" && echo yes || echo NO)
  printf "| %d | %.0f | %s |\n" "$shards" "$wall" "$same" >> "$report"
done
cat "$report"

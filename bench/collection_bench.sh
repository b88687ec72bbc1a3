#!/usr/bin/env bash
# A collection end to end (issue 35): the images of several folders pooled into one collection, through
# superncn_colmap_match at its shipped defaults (1600 px, retrieval pairs K = 10, refinement, import, COLMAP's
# verification and mapper) and through COLMAP's own SIFT pipeline (feature_extractor at 1600 px,
# exhaustive_matcher, mapper) on the same images, both with every core; per stage the wall time, and the models of
# each (how many, images registered and points in all, the largest's reprojection error). Writes
# OUT_DIR/COLLECTION.md.
# Usage: bench/collection_bench.sh BUILD_DIR OUT_DIR IMAGE_DIR [IMAGE_DIR ...]
set -euo pipefail
build=$1
out=$2
shift 2
match=$build/colmap_plugin/superncn_colmap_match
mkdir -p "$out"
rm -rf "$out/images" "$out/superncn" "$out/sift"
mkdir -p "$out/images" "$out/superncn/model" "$out/sift/model"
for dir in "$@"; do
  prefix=$(basename "$(dirname "$dir")")_$(basename "$dir")
  for f in "$dir"/*; do
    case "${f,,}" in *.jpg | *.jpeg | *.png) ln -s "$(realpath "$f")" "$out/images/${prefix}_$(basename "$f")" ;; esac
  done
done
n=$(ls "$out/images" | wc -l)
declare -A t
# timed NAME LOG COMMAND...: runs COMMAND with its output in LOG, its wall seconds in t[NAME].
timed() {
  local name=$1 log=$2 start
  shift 2
  start=$(date +%s.%N)
  "$@" > "$log" 2>&1
  t[$name]=$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { printf "%.0f", b - a }')
}
# Over the models of a mapper output folder: how many, the images registered and the points in all of them, and the
# largest model's mean reprojection error.
models() {
  count=0 registered=0 points=0 largest=0 error=-
  for m in "$1"/*/; do
    [ -f "$m/images.bin" ] || continue
    read -r r p e <<< "$(colmap model_analyzer --path "$m" 2>&1 | awk '/Registered images/ {r = $NF}
      /Points:/ {p = $NF} /Mean reprojection error/ {e = $NF} END {print r, p, e}')"
    count=$((count + 1)) registered=$((registered + r)) points=$((points + p))
    if [ "$r" -gt "$largest" ]; then largest=$r error=$e; fi
  done
  echo "$count $registered $points $error"
}
flags=(--database_path "$out/superncn/db.db" --image_path "$out/images" --pairing retrieval --num_neighbours 10
       --colmap_threads -1 --output_path "$out/superncn/model" --reconstruct)
for stage in extract match refine import; do
  timed "$stage" "$out/superncn/$stage.log" "$match" "${flags[@]}" --stage "$stage"
done
pairs=$(grep -E '^  pairs: ' "$out/superncn/match.log" | tail -1 | awk '{print $2}')
read -r s_models s_reg s_pts s_err <<< "$(models "$out/superncn/model")"

sdb=$out/sift/db.db
timed sift_extract "$out/sift/extract.log" colmap feature_extractor --database_path "$sdb" --image_path "$out/images" \
  --SiftExtraction.use_gpu 0 --SiftExtraction.max_image_size 1600 --ImageReader.camera_model SIMPLE_RADIAL
timed sift_match "$out/sift/match.log" colmap exhaustive_matcher --database_path "$sdb" --SiftMatching.use_gpu 0
timed sift_map "$out/sift/mapper.log" colmap mapper --database_path "$sdb" --image_path "$out/images" \
  --output_path "$out/sift/model"
read -r c_models c_reg c_pts c_err <<< "$(models "$out/sift/model")"

total=$((t[extract] + t[match] + t[refine] + t[import]))
sift_total=$((t[sift_extract] + t[sift_match] + t[sift_map]))
{
  echo "# A collection end to end ($(date -u +%F), $(nproc) cores)"
  echo
  echo "$n images pooled from: $*. SuperNCN: superncn_colmap_match's defaults, retrieval pairs K = 10 ($pairs"
  echo "pairs), \`--colmap_threads -1\`; COLMAP SIFT: feature_extractor (1600 px, CPU), exhaustive_matcher"
  echo "($((n * (n - 1) / 2)) pairs, CPU), mapper. Wall seconds; the models: how many, images registered and points"
  echo "in all of them, the largest model's mean reprojection error."
  echo
  echo "| pipeline | features | matching | refinement | import + verification + mapper | total | x COLMAP | models / registered / points / reprojection error |"
  echo "|---|---|---|---|---|---|---|---|"
  awk -v a="${t[extract]}" -v b="${t[match]}" -v c="${t[refine]}" -v d="${t[import]}" -v T="$total" -v S="$sift_total" \
    -v r="$s_models / $s_reg/$n / $s_pts / $s_err" 'BEGIN { printf "| SuperNCN | %d | %d | %d | %d | %d | %.2f | %s |\n", a, b, c, d, T, T / S, r }'
  echo "| COLMAP SIFT | ${t[sift_extract]} | ${t[sift_match]} | - | ${t[sift_map]} | $sift_total | 1.0 | $c_models / $c_reg/$n / $c_pts / $c_err |"
} > "$out/COLLECTION.md"
cat "$out/COLLECTION.md"

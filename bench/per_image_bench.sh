#!/usr/bin/env bash
# Per image at the shipped size beside COLMAP SIFT (issue 35's per-image table): strecha_entry-P10's first VIEWS
# views of images_2048 (2048x1365, so both see 1600 px), back to back on the same cores: `superncn_colmap_match
# --stage extract` at the shipped defaults (8 adaptation warps, SIFT, the refinement's conv2 samples), the same in one
# pass (`--preset one_pass`), and COLMAP's CPU `feature_extractor` at 1600 px. Wall seconds and peak RSS
# (/usr/bin/time); with ONE_PASS_WEIGHTS, also one pass with that model (a keypoint branch, say). Validation data
# only. Writes OUT_DIR/PER_IMAGE.md.
# Usage: bench/per_image_bench.sh BUILD_DIR OUT_DIR [VIEWS] [ONE_PASS_WEIGHTS]
set -euo pipefail
build=$1
out=$2
views=${3:-7}
one_pass_weights=${4:-}
data=$(cd "$(dirname "$0")/../../shared/data" && pwd)
rm -rf "$out/images" "$out"/db_* "$out"/sift.db
mkdir -p "$out/images"
for f in $(ls "$data/train/multiview/strecha_entry-P10/images_2048" | head -n "$views"); do
  ln -s "$data/train/multiview/strecha_entry-P10/images_2048/$f" "$out/images/$f"
done
declare -A wall rss
# Runs a command under /usr/bin/time; its wall seconds and peak RSS (GB) go to wall[$1], rss[$1].
measure() {
  local name=$1
  shift
  /usr/bin/time -f "%e %M" -o "$out/$name.time" "$@" > "$out/$name.log" 2>&1
  read -r wall[$name] kb < "$out/$name.time"
  rss[$name]=$(awk -v k="$kb" 'BEGIN { printf "%.2f", k / 1048576 }')
}
measure superncn "$build/colmap_plugin/superncn_colmap_match" --database_path "$out/db_shipped.db" \
  --image_path "$out/images" --stage extract
measure one_pass "$build/colmap_plugin/superncn_colmap_match" --database_path "$out/db_one_pass.db" \
  --image_path "$out/images" --stage extract --preset one_pass
rows="superncn one_pass"
if [[ -n $one_pass_weights ]]; then
  measure one_pass_model "$build/colmap_plugin/superncn_colmap_match" --database_path "$out/db_one_pass_model.db" \
    --image_path "$out/images" --stage extract --preset one_pass --weights "$one_pass_weights"
  rows="$rows one_pass_model"
fi
measure colmap colmap feature_extractor --database_path "$out/sift.db" --image_path "$out/images" \
  --SiftExtraction.use_gpu 0 --SiftExtraction.max_image_size 1600
{
  echo "# Per image at 1600 px ($(date -u +%F), $(nproc) cores)"
  echo
  echo "strecha_entry-P10, $views views of images_2048 (2048x1365), each extracted at 1600 px, back to back; wall"
  echo "seconds include the process start, the model load, decoding and the file writes. Command:"
  echo "\`bench/per_image_bench.sh build OUT $views${one_pass_weights:+ $one_pass_weights}\`."
  echo
  echo "| | wall ($views images) | per image | against COLMAP SIFT | peak RSS GB |"
  echo "|---|---|---|---|---|"
  for name in $rows colmap; do
    case $name in
      superncn) label="\`superncn_colmap_match --stage extract\` (shipped: 8 adaptation warps, SIFT, conv2 samples)" ;;
      one_pass) label="the same, \`--preset one_pass\` (one pass)" ;;
      one_pass_model) label="one pass with \`--weights $(basename "$one_pass_weights")\`" ;;
      colmap) label="\`colmap feature_extractor\` (CPU, 1600 px)" ;;
    esac
    awk -v l="$label" -v w="${wall[$name]}" -v c="${wall[colmap]}" -v n="$views" -v r="${rss[$name]}" \
      'BEGIN { printf "| %s | %.1f s | %.2f s | %.2fx | %s |\n", l, w, w / n, w / c, r }'
  done
} > "$out/PER_IMAGE.md"
cat "$out/PER_IMAGE.md"

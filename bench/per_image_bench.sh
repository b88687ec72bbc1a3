#!/usr/bin/env bash
# Per image at the shipped size beside COLMAP SIFT (issue 35's per-image table): strecha_entry-P10's first VIEWS
# views of images_2048 (2048x1365, so both see 1600 px), back to back on the same cores: `superncn_colmap_match
# --stage extract` at the shipped defaults (the one-pass model, SIFT, the refinement's conv2 samples and windows),
# the same without the windows (`--refinement_patches 0`), v9 with its 8 adaptation warps (`--weights
# superncn_v9.pt --preset adapted`, the earlier defaults), and COLMAP's CPU `feature_extractor` at 1600 px. Wall
# seconds and peak RSS (/usr/bin/time); with OTHER_WEIGHTS, also the defaults with that model (another keypoint
# branch, say). Validation data only. Writes OUT_DIR/PER_IMAGE.md.
# Usage: bench/per_image_bench.sh BUILD_DIR OUT_DIR [VIEWS] [OTHER_WEIGHTS]
set -euo pipefail
build=$1
out=$2
views=${3:-7}
other_weights=${4:-}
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
measure no_windows "$build/colmap_plugin/superncn_colmap_match" --database_path "$out/db_no_windows.db" \
  --image_path "$out/images" --stage extract --refinement_patches 0
measure adapted "$build/colmap_plugin/superncn_colmap_match" --database_path "$out/db_adapted.db" \
  --image_path "$out/images" --stage extract --weights superncn_v9.pt --preset adapted
rows="superncn no_windows adapted"
if [[ -n $other_weights ]]; then
  measure other "$build/colmap_plugin/superncn_colmap_match" --database_path "$out/db_other.db" \
    --image_path "$out/images" --stage extract --weights "$other_weights"
  rows="$rows other"
fi
measure colmap colmap feature_extractor --database_path "$out/sift.db" --image_path "$out/images" \
  --SiftExtraction.use_gpu 0 --SiftExtraction.max_image_size 1600
{
  echo "# Per image at 1600 px ($(date -u +%F), $(nproc) cores)"
  echo
  echo "strecha_entry-P10, $views views of images_2048 (2048x1365), each extracted at 1600 px, back to back; wall"
  echo "seconds include the process start, the model load, decoding and the file writes. Command:"
  echo "\`bench/per_image_bench.sh build OUT $views${other_weights:+ $other_weights}\`."
  echo
  echo "| | wall ($views images) | per image | against COLMAP SIFT | peak RSS GB |"
  echo "|---|---|---|---|---|"
  for name in $rows colmap; do
    case $name in
      superncn) label="\`superncn_colmap_match --stage extract\` (shipped: the one-pass model, SIFT, conv2 samples and windows)" ;;
      no_windows) label="the same, \`--refinement_patches 0\` (no windows)" ;;
      adapted) label="the same, \`--weights superncn_v9.pt --preset adapted\` (8 adaptation warps)" ;;
      other) label="the defaults with \`--weights $(basename "$other_weights")\`" ;;
      colmap) label="\`colmap feature_extractor\` (CPU, 1600 px)" ;;
    esac
    awk -v l="$label" -v w="${wall[$name]}" -v c="${wall[colmap]}" -v n="$views" -v r="${rss[$name]}" \
      'BEGIN { printf "| %s | %.1f s | %.2f s | %.2fx | %s |\n", l, w, w / n, w / c, r }'
  done
} > "$out/PER_IMAGE.md"
cat "$out/PER_IMAGE.md"

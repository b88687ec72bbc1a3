#!/usr/bin/env bash
# Which --max_image_size (issue 24): relative pose and epipolar precision of the shipped defaults (sparse NC) on the
# full-resolution validation views, train/multiview/strecha_entry-P10/images_2048 (2048x1365, cameras_2048), at
# 1024, 1600 and 1920 px, with COLMAP-style SIFT (OpenCV, ratio test) at the same sizes beside it. Validation data
# only; eval/ is never used to choose.
# Usage: bench/resolution_eval.sh BUILD_DIR OUT_FILE [SIZES...]
set -euo pipefail
build=$1
out=$2
shift 2
sizes=${*:-1024 1600 1920}
scene=$(cd "$(dirname "$0")/../../shared/data/train/multiview/strecha_entry-P10" && pwd)
{
  echo "# Image size on strecha_entry-P10 at full resolution ($(date -u +%F), $(nproc) cores, shipped model and defaults)"
  echo
  echo "21 pairs of 7 views, 2048x1365 views (images_2048) resized to each size; pose by 5-point RANSAC (1 px) with the"
  echo "ground-truth intrinsics; s/pair includes extracting both images. Command: \`bench/resolution_eval.sh\`."
  echo
} > "$out"
header=1
for size in $sizes; do
  "$build/bench/superncn_multiview_eval" --scene "$scene" --images_folder images_2048 --cameras_folder cameras_2048 \
    --methods superncn sift --max_image_size "$size" | { if [[ $header == 1 ]]; then cat; else tail -n +3; fi; } \
    | sed "s/^| strecha_entry-P10 |/| strecha_entry-P10 @ $size |/" | tee -a "$out"
  header=0
done

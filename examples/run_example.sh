#!/usr/bin/env bash
# The example on its own data: renders a synthetic textured scene (10 views, day and night), computes SIFT matches
# with OpenCV as an external tool would, imports them with superncn_import (COLMAP verification), maps with COLMAP
# and prints the reconstruction summary.
# Usage: examples/run_example.sh BUILD_DIR WORK_DIR
set -euo pipefail
build=${1:?build folder}
work=${2:?work folder}
mkdir -p "$work"
"$build/examples/superncn_make_synthetic_scene" --output_path "$work/images"
"$build/bench/superncn_opencv_features" --image_path "$work/images" --output_dir "$work/features" \
  --format colmap_text --method sift --max_keypoints 4000
rm -f "$work/database.db"
# The synthetic cameras are pinhole with f = 520 px, principal point at the centre.
"$build/importer/superncn_import" --database_path "$work/database.db" --image_path "$work/images" \
  --format colmap_text --keypoints_dir "$work/features/keypoints" --matches_path "$work/features/matches.txt" \
  --camera_model PINHOLE --single_camera 1 --camera_params 520,520,320,240 \
  --reconstruct --output_path "$work/sparse"

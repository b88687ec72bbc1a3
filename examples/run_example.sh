#!/usr/bin/env bash
# The example on its own data: renders a synthetic textured scene (10 views on an arc, alternating day and night),
# 1. matches it with SuperNCN (superncn_colmap_match: keypoints + matches into a COLMAP database, COLMAP
#    verification, COLMAP mapper) and prints the reconstruction summary;
# 2. for comparison, the import path: OpenCV SIFT as an external tool -> superncn_import -> COLMAP.
# Usage: examples/run_example.sh BUILD_DIR WORK_DIR [extra superncn_colmap_match flags, e.g. --allow_untrained]
set -euo pipefail
build=${1:?build folder}
work=${2:?work folder}
shift 2
mkdir -p "$work"
"$build/examples/superncn_make_synthetic_scene" --output_path "$work/images"
# The synthetic cameras are pinhole with f = 520 px, principal point at the centre: known intrinsics.
camera=(--camera_model PINHOLE --single_camera 1 --camera_params 520,520,320,240)

echo "== SuperNCN: superncn_colmap_match =="
rm -rf "$work/superncn.db" "$work/superncn_sparse"
"$build/colmap_plugin/superncn_colmap_match" --database_path "$work/superncn.db" --image_path "$work/images" \
  --pairing sequential --sequential_overlap 4 --max_image_size 640 "${camera[@]}" \
  --reconstruct --output_path "$work/superncn_sparse" "$@"

echo "== OpenCV SIFT through superncn_import =="
"$build/bench/superncn_opencv_features" --image_path "$work/images" --output_dir "$work/features" \
  --format colmap_text --method sift --max_keypoints 4000 --pairing sequential --sequential_overlap 4
rm -rf "$work/sift.db" "$work/sift_sparse"
"$build/importer/superncn_import" --database_path "$work/sift.db" --image_path "$work/images" \
  --format colmap_text --keypoints_dir "$work/features/keypoints" --matches_path "$work/features/matches.txt" \
  "${camera[@]}" --reconstruct --output_path "$work/sift_sparse"

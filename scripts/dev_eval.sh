#!/usr/bin/env bash
# The validation tables of models/MODEL_CARD.md: validation data only (train/webcam/courbevoie, the held-out photos
# and train/multiview/strecha_entry-P10; never eval/ or sfm/). Every choice (schedule, loss, thresholds) is made on
# these numbers.
# Usage: scripts/dev_eval.sh MAX_PAIRS MODEL.pt [MODEL.pt ...]   (from the repository root, after scripts/build.sh;
# about 10 minutes a model with 15 pairs, most of it the 1024 px multi-view pass)
# DEV_EVAL_FLAGS adds matcher flags, e.g. DEV_EVAL_FLAGS="--keypoint_adaptation_warps 0 --keypoint_nms_radius 0"
# (the paper's keypoint selection, the defaults before 2026-12-16).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
pairs=${1:?usage: scripts/dev_eval.sh MAX_PAIRS MODEL.pt [MODEL.pt ...]}
shift
data=${SUPERNCN_TRAIN_DATA:-$root/../shared/data/train}
photos=$root/models/superncn_validation_photos.txt
cd "$root"  # the photo list holds paths relative to the repository root
"$root/build/bench/superncn_homography_eval" --set "webcam:$data/webcam/courbevoie" --set "photos:$photos" \
  --set "photos_warp:$photos" --methods superncn superncn_no_lc superncn_no_nc sift --weights "$@" --max_pairs "$pairs" \
  --max_image_size 480 ${DEV_EVAL_FLAGS:-}
# Real 3D structure (held out of training): relative pose and the matches' epipolar error on strecha_entry-P10's 21
# pairs, at 640 px and at the command's default 1024 px.
for size in 640 1024; do
  "$root/build/bench/superncn_multiview_eval" --scene "$data/multiview/strecha_entry-P10" \
    --methods superncn superncn_no_lc sift --weights "$@" --max_image_size "$size" ${DEV_EVAL_FLAGS:-}
done

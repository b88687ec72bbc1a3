#!/usr/bin/env bash
# The validation tables of models/MODEL_CARD.md: validation data only (train/webcam/courbevoie, the held-out photos,
# train/multiview/strecha_entry-P10 and train/multiview/magsac_pairs; never eval/ or sfm/). Every choice (schedule,
# loss, thresholds) is made on these numbers together, by the rule in the model card.
# Usage: scripts/dev_eval.sh MAX_PAIRS MODEL.pt [MODEL.pt ...]   (from the repository root, after scripts/build.sh;
# the model card's tables since 2026-12-24 use MAX_PAIRS 120 with 3 draws: 120 courbevoie pairs, 105 of each photo
# set; the homography sets take ~8 minutes a model with the 8 adaptation warps, ~2 in one pass, and magsac_pairs
# with 8 warps ~15)
# DEV_EVAL_METHODS replaces the SuperNCN methods (default: superncn superncn_network superncn_no_lc: the shipped
# defaults, the network alone without SIFT, the paper's merge); DEV_EVAL_OUT is where the
# per-pair CSV of magsac_pairs goes (default: build/dev_eval).
# DEV_EVAL_DRAWS: warps (and nights) of each held-out photo (default 3; 1: the sets before 2026-12-24, which are the
# first draw). The homographies' per-pair results go to $DEV_EVAL_OUT/homography_pairs.tsv; DEV_EVAL_BASELINE names
# another run's file to compare with pair by pair (the pairs each solves within 3 px, with a sign test).
# DEV_EVAL_FLAGS adds matcher flags, e.g. DEV_EVAL_FLAGS="--keypoint_adaptation_warps 0 --keypoint_nms_radius 0"
# (the paper's keypoint selection, the defaults before 2026-12-16).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
pairs=${1:?usage: scripts/dev_eval.sh MAX_PAIRS MODEL.pt [MODEL.pt ...]}
shift
data=${SUPERNCN_TRAIN_DATA:-$root/../shared/data/train}
photos=$root/models/superncn_validation_photos.txt
methods=${DEV_EVAL_METHODS:-superncn superncn_network superncn_no_lc}
out=${DEV_EVAL_OUT:-$root/build/dev_eval}
mkdir -p "$out"
cd "$root"  # the photo list holds paths relative to the repository root
"$root/build/bench/superncn_homography_eval" --set "webcam:$data/webcam/courbevoie" --set "photos:$photos" \
  --set "photos_warp:$photos" --methods $methods superncn_no_nc sift --weights "$@" --max_pairs "$pairs" \
  --draws "${DEV_EVAL_DRAWS:-3}" --max_image_size 480 --pairs_tsv "$out/homography_pairs.tsv" \
  ${DEV_EVAL_BASELINE:+--baseline_pairs_tsv "$DEV_EVAL_BASELINE"} ${DEV_EVAL_FLAGS:-}
# Wide baselines with scale, rotation and viewpoint change (held out of training): magsac_pairs at the command's
# size (its images are <= 1024 px, so whole), beside OpenCV SIFT and COLMAP SIFT; a row per pair in the CSV.
"$root/build/bench/superncn_correspondence_eval" --dir "$data/multiview/magsac_pairs" --methods $methods sift \
  colmap_sift --weights "$@" --csv "$out/magsac_pairs.csv" --work_dir "$out/work" ${DEV_EVAL_FLAGS:-}
# Real 3D structure (held out of training): relative pose and the matches' epipolar error on strecha_entry-P10's 21
# pairs at 640 px, and at the command's 1600 px from the 2048 px views.
"$root/build/bench/superncn_multiview_eval" --scene "$data/multiview/strecha_entry-P10" \
  --methods $methods sift --weights "$@" --max_image_size 640 ${DEV_EVAL_FLAGS:-}
"$root/build/bench/superncn_multiview_eval" --scene "$data/multiview/strecha_entry-P10" --images_folder images_2048 \
  --cameras_folder cameras_2048 --methods $methods sift --weights "$@" --max_image_size 1600 ${DEV_EVAL_FLAGS:-}

#!/usr/bin/env bash
# The dev-set table of models/MODEL_CARD.md: validation data only (train/webcam/courbevoie and the held-out photos,
# never eval/ or sfm/). Every choice (schedule, loss, thresholds) is made on these numbers.
# Usage: scripts/dev_eval.sh MAX_PAIRS MODEL.pt [MODEL.pt ...]   (from the repository root, after scripts/build.sh)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
pairs=${1:?usage: scripts/dev_eval.sh MAX_PAIRS MODEL.pt [MODEL.pt ...]}
shift
data=${SUPERNCN_TRAIN_DATA:-$root/../shared/data/train}
photos=$root/models/superncn_validation_photos.txt
cd "$root"  # the photo list holds paths relative to the repository root
"$root/build/bench/superncn_homography_eval" --set "webcam:$data/webcam/courbevoie" --set "photos:$photos" \
  --set "photos_warp:$photos" --methods superncn superncn_no_lc superncn_no_nc sift --weights "$@" --max_pairs "$pairs" \
  --max_image_size 480

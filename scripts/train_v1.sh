#!/usr/bin/env bash
# The exact commands that produced models/superncn_v1.pt (and, with DA=0, models/superncn_v1_noda.pt).
# Resumable: rerun the same command after an interruption and each stage continues from its last checkpoint.
# Usage: scripts/train_v1.sh [DA=1|0] [REVERSAL_WEIGHT=0.1]   (from the repository root, after scripts/build.sh)
# A reversal weight other than 0.1 is an experiment: it trains into training_runs/superncn_v1_rev<w> and ships nothing.
set -euo pipefail
da=${1:-1}
reversal=${2:-0.1}
root=$(cd "$(dirname "$0")/.." && pwd)
data=${SUPERNCN_TRAIN_DATA:-$root/../shared/data/train}
name=$([ "$da" = 1 ] && echo superncn_v1 || echo superncn_v1_noda)
[ "$reversal" = 0.1 ] || name=superncn_v1_rev$reversal
run=$root/training_runs/$name
# Validation folder held out of training: webcam/courbevoie (and a seeded 10 % of the photos, inside the trainer).
webcams=()
for d in "$data"/webcam/*/; do
  case "$d" in */courbevoie/) ;; *) webcams+=("${d%/}") ;; esac
done
common=(--photo_dirs "$data/photos" --webcam_dirs "${webcams[@]}" --crop_width 256 --crop_height 192)
"$root/build/training/superncn_train" features "${common[@]}" --run_dir "$run/stage1" --steps 3000 \
  --batch_pairs 2 --domain_adaptation "$da" --reversal_weight "$reversal" --stem_channels 32 --checkpoint_every 100 \
  --num_threads 2
"$root/build/training/superncn_train" nc "${common[@]}" --features_checkpoint "$run/stage1/stage1.pt" \
  --run_dir "$run/nc" --output_model "$run/$name.pt" --num_pairs 400 --steps 300 --batch 8 --num_threads 2 \
  --notes "stage 1: 3000 steps x 2 pairs at 256x192, CPU (2 cores)"
if [ "$reversal" = 0.1 ]; then
  cp "$run/$name.pt" "$root/models/$name.pt"
  echo "wrote models/$name.pt"
else
  echo "experiment: $run/$name.pt (not shipped)"
fi

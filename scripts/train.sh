#!/usr/bin/env bash
# The exact commands that produced the shipped models: models/superncn_<VERSION>.pt and, with DA=0, the
# no-domain-adaptation ablation models/superncn_<VERSION>_noda.pt.
# Resumable: rerun the same command after an interruption and each stage continues from its last checkpoint.
# Usage: scripts/train.sh VERSION [DA=1|0] [REVERSAL_WEIGHT]   (from the repository root, after scripts/build.sh)
#   v1: SuperPoint's hinge descriptor losses, reversal weight 0.1.
#   v2: InfoNCE descriptor losses (1/16 cells, keypoints on the 1/8 map), reversal weight 1.0.
# A reversal weight other than the version's is an experiment: it trains into training_runs/<name>_rev<w> and
# ships nothing.
set -euo pipefail
version=${1:?usage: scripts/train.sh v1|v2 [DA=1|0] [REVERSAL_WEIGHT]}
da=${2:-1}
case "$version" in
  v1) descriptor_loss=hinge; default_reversal=0.1 ;;
  v2) descriptor_loss=nce; default_reversal=1.0 ;;
  *) echo "scripts/train.sh: unknown version $version (v1 or v2)" >&2; exit 2 ;;
esac
reversal=${3:-$default_reversal}
root=$(cd "$(dirname "$0")/.." && pwd)
data=${SUPERNCN_TRAIN_DATA:-$root/../shared/data/train}
name=superncn_$version$([ "$da" = 1 ] || echo _noda)
[ "$reversal" = "$default_reversal" ] || name=${name}_rev$reversal
run=$root/training_runs/$name
# Validation folder held out of training: webcam/courbevoie (and a seeded 10 % of the photos, inside the trainer).
webcams=()
for d in "$data"/webcam/*/; do
  case "$d" in */courbevoie/) ;; *) webcams+=("${d%/}") ;; esac
done
common=(--photo_dirs "$data/photos" --webcam_dirs "${webcams[@]}" --crop_width 256 --crop_height 192)
"$root/build/training/superncn_train" features "${common[@]}" --run_dir "$run/stage1" --steps 3000 \
  --batch_pairs 2 --domain_adaptation "$da" --reversal_weight "$reversal" --descriptor_loss "$descriptor_loss" \
  --stem_channels 32 --checkpoint_every 100 --num_threads "${SUPERNCN_TRAIN_THREADS:-2}"
"$root/build/training/superncn_train" nc "${common[@]}" --features_checkpoint "$run/stage1/stage1.pt" \
  --run_dir "$run/nc" --output_model "$run/$name.pt" --num_pairs 400 --steps 300 --batch 8 \
  --num_threads "${SUPERNCN_TRAIN_THREADS:-2}" \
  --notes "$version stage 1: 3000 steps x 2 pairs at 256x192, $descriptor_loss descriptor loss, reversal weight $reversal, CPU"
plot=$root/build/training/superncn_plot_log
out=$root/models
[ "$reversal" = "$default_reversal" ] || out=$run
"$plot" --csv "$run/stage1/log.csv" --columns detector descriptor16 descriptor8 domain --output "$out/${name}_stage1_loss.png" \
  --title "$name stage 1"
"$plot" --csv "$run/nc/nc_log.csv" --columns loss score_positive score_negative --output "$out/${name}_nc_loss.png" \
  --title "$name stage 2 (NC)"
if [ "$reversal" = "$default_reversal" ]; then
  cp "$run/$name.pt" "$root/models/$name.pt"
  echo "wrote models/$name.pt and its loss plots"
else
  echo "experiment: $run/$name.pt (not shipped)"
fi

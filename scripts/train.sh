#!/usr/bin/env bash
# The exact commands that produced the shipped models: models/superncn_<VERSION>.pt and, with DA=0, the
# no-domain-adaptation ablation models/superncn_<VERSION>_noda.pt.
# Resumable: rerun the same command after an interruption and each stage continues from its last checkpoint.
# Usage: scripts/train.sh VERSION [DA=1|0] [REVERSAL_WEIGHT]   (from the repository root, after scripts/build.sh)
#   v1: SuperPoint's hinge descriptor losses, reversal weight 0.1.
#   v2: InfoNCE descriptor losses (1/16 cells, keypoints on the 1/8 map), reversal weight 1.0.
#   v3: v2's 3000 steps, then 1500 more with a cosine learning-rate decay to 0.1x and (with DA) reversal weight 3.0
#       against an adversary that takes 3 extra steps per step. A v2 run folder copied to training_runs/superncn_v3*
#       (stage1/ only) skips the first phase, which is how v3 was trained.
#   v4: v3's 4500 steps, then 1500 more (cosine from 2e-4 to 5e-5) with (DA) a class-balanced domain loss, reversal
#       weight 3.0 and the 3 extra adversary steps: unbalanced, the adversary never beat predicting "day".
#   v5: v4's 6000 steps, then to 8800 at a constant 1e-4 with (DA) the confusion objective (the encoder pulled to a
#       uniform domain output; Tzeng et al. 2015) against an adversary taking 5 extra steps on a replay of 256 recent
#       images (batches of 32): weight 2.0 to 6800, then 4.0. Without DA one command from 6000 to 8800. A v4 run
#       folder copied to training_runs/superncn_v5* (stage1/ only) skips v4's phases, which is how v5 was trained.
#   v6: v5's 8800 steps, then 2000 more (to 10800) with v5's last settings: (DA) confusion weight 4.0, 1e-4. A v5 run
#       folder copied to training_runs/superncn_v6* (stage1/ only) skips v5's phases, which is how v6 was trained.
#   v7: from scratch with BatchNorm after every 3x3 conv. Phase A (shared by v7 and v7_noda): 1200 steps of the
#       detector loss alone, 4 pairs a step, Adam 1e-3 (trained jointly from the start, the detector loss stayed at
#       ~1.0 for 1000 steps: it never learnt where in a cell the corner is). Phase B, to V7_STEPS (default 5000): all
#       losses, the detector weighted 4, 2 pairs a step, a cosine decay to 0.05x from 3000, and (DA) v5's confusion
#       objective (weight 4.0 on the DANN ramp, 5 adversary steps on a replay of 256 images, class-balanced).
#   v8: v7's 5000 steps, then to V8_STEPS (default 7000) at a constant 1e-4 with the BatchNorm statistics frozen
#       (--freeze_batch_norm): in training mode each layer normalised by its batch of 4 images, which hid a
#       condition's global shift from v7's adversary (its accuracy ~0.25, chance 0.2) while the probe on inference
#       features read 0.65. A v7 run folder copied to training_runs/superncn_v8* (stage1/ only) skips v7's phases,
#       which is how v8 was trained.
#   v9: v8 with phase C to V9_STEPS (default 8000): on the validation probe 0.458 -> 0.405 with the dev sets level.
#       A v8 run folder copied to training_runs/superncn_v9* (stage1/ only) skips to the last 1000 steps, which is how
#       v9 was trained.
#   v10: v9's network (init_model) fine-tuned V10_STEPS (default 2000) with half its pairs from real viewpoint change
#       (train/multiview/strecha_castle-P30, neighbouring views, the epipolar InfoNCE of training/losses.h), then NC.
# A reversal weight other than the version's is an experiment: it trains into training_runs/<name>_rev<w> and
# ships nothing.
set -euo pipefail
version=${1:?usage: scripts/train.sh v1|v2|v3|v4|v5|v6|v7|v8|v9|v10 [DA=1|0] [REVERSAL_WEIGHT]}
da=${2:-1}
second_reversal=
case "$version" in
  v1) descriptor_loss=hinge; default_reversal=0.1 ;;
  v2) descriptor_loss=nce; default_reversal=1.0 ;;
  v3|v4|v5|v6) descriptor_loss=nce; default_reversal=1.0; second_reversal=3.0 ;;
  v7|v8|v9|v10) descriptor_loss=nce; default_reversal=4.0 ;;
  *) echo "scripts/train.sh: unknown version $version (v1 ... v10)" >&2; exit 2 ;;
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
threads=${SUPERNCN_TRAIN_THREADS:-2}
v7_flags=(--batch_norm 1 --descriptor_loss "$descriptor_loss" --stem_channels 32 --checkpoint_every 100
  --num_threads "$threads")
domain_flags=(--domain_adaptation "$da" --domain_objective confusion --reversal_weight "$reversal" --domain_steps 5
  --domain_replay_size 256 --domain_replay_batch 32 --balanced_domain_loss 1)
if [ "$version" = v10 ]; then
  # Real viewpoint change: castle-P30's neighbouring views (ground-truth cameras) beside the warps and webcams,
  # supervised by the epipolar InfoNCE; entry-P10 stays held out. Both stages see them (NC: as positive pairs).
  common+=(--multiview_dirs "$data/multiview/strecha_castle-P30" --multiview_probability 0.5 --multiview_max_gap 2)
  steps=${V10_STEPS:-2000}
  "$root/build/training/superncn_train" features "${common[@]}" --run_dir "$run/stage1" --steps "$steps" \
    --init_model "$root/models/superncn_v9$([ "$da" = 1 ] || echo _noda).pt" --batch_pairs 2 --learning_rate 1e-4 \
    --freeze_batch_norm 1 --detector_weight 4 "${domain_flags[@]}" "${v7_flags[@]}"
  notes="v10 stage 1: v9's network fine-tuned $steps steps (2 pairs at 256x192, constant 1e-4, BatchNorm statistics frozen, detector weight 4) with half the pairs from strecha_castle-P30's neighbouring views (gap <= 2) under the epipolar InfoNCE$([ "$da" = 1 ] && echo ", confusion objective weight $reversal with a fresh adversary" || echo ", no domain classifier")"
elif [ "$version" = v7 ] || [ "$version" = v8 ] || [ "$version" = v9 ]; then
  detector_steps=1200
  decay_start=3000
  steps=${V7_STEPS:-5000}
  v7_flags=(--batch_norm 1 --descriptor_loss "$descriptor_loss" --stem_channels 32 --checkpoint_every 100
    --num_threads "$threads")
  # Phases B and C: (DA) v5's confusion objective against an adversary with 5 extra steps on a replay of 256 images.
  domain_flags=(--domain_adaptation "$da" --domain_objective confusion --reversal_weight "$reversal" --domain_steps 5
    --domain_replay_size 256 --domain_replay_batch 32 --balanced_domain_loss 1)
  # Phase A, shared by v7 and v7_noda (no domain classifier yet): the detector alone, from scratch.
  detector_run=$root/training_runs/superncn_v7_detector/stage1
  "$root/build/training/superncn_train" features "${common[@]}" --run_dir "$detector_run" --steps $detector_steps \
    --batch_pairs 4 --learning_rate 1e-3 --descriptor_weight 0 --fine_descriptor_weight 0 --domain_adaptation 0 \
    --detector_weight 1 "${v7_flags[@]}"
  [ -d "$run/stage1" ] || { mkdir -p "$run" && cp -r "$detector_run" "$run/stage1"; }
  # Phase B: everything, the detector weighted 4x so the descriptor losses do not wash its localisation out.
  "$root/build/training/superncn_train" features "${common[@]}" --run_dir "$run/stage1" --steps "$steps" \
    --batch_pairs 2 --learning_rate 1e-3 --lr_decay_start $decay_start --lr_final_fraction 0.05 --detector_weight 4 \
    "${domain_flags[@]}" "${v7_flags[@]}"
  notes="$version stage 1: from scratch with BatchNorm; $detector_steps steps of the detector alone (4 pairs, 1e-3), then to $steps with all losses (2 pairs at 256x192, detector weight 4, cosine to 0.05x from $decay_start), $descriptor_loss descriptor loss$([ "$da" = 1 ] && echo ", confusion objective weight $reversal (5 adversary steps on a replay of 256)" || echo ", no domain classifier")"
  if [ "$version" = v8 ] || [ "$version" = v9 ]; then
    # Phase C: the same losses with the BatchNorm statistics frozen, so the adversary sees inference's features.
    if [ "$version" = v8 ]; then steps=${V8_STEPS:-7000}; else steps=${V9_STEPS:-8000}; fi
    "$root/build/training/superncn_train" features "${common[@]}" --run_dir "$run/stage1" --steps "$steps" \
      --batch_pairs 2 --learning_rate 1e-4 --lr_decay_start 0 --freeze_batch_norm 1 --detector_weight 4 \
      "${domain_flags[@]}" "${v7_flags[@]}"
    notes="$notes; then to $steps at a constant 1e-4 with the BatchNorm statistics frozen"
  fi
else
# v1-v6 trained before BatchNorm and the confusion objective: what they differ in from today's defaults (which are
# v9's), given explicitly.
v1_flags=(--batch_norm 0 --detector_weight 1 --domain_objective reversal)
"$root/build/training/superncn_train" features "${common[@]}" --run_dir "$run/stage1" --steps 3000 \
  --batch_pairs 2 --domain_adaptation "$da" --reversal_weight "$reversal" --descriptor_loss "$descriptor_loss" \
  --balanced_domain_loss 0 --stem_channels 32 --checkpoint_every 100 --num_threads "$threads" \
  --learning_rate 5e-4 --domain_steps 0 --domain_replay_size 0 "${v1_flags[@]}"
steps=3000
if [ "$version" != v1 ] && [ "$version" != v2 ]; then
  steps=4500
  "$root/build/training/superncn_train" features "${common[@]}" --run_dir "$run/stage1" --steps $steps \
    --batch_pairs 2 --domain_adaptation "$da" --reversal_weight "$second_reversal" --descriptor_loss "$descriptor_loss" \
    --domain_steps 3 --lr_decay_start 3000 --lr_final_fraction 0.1 --balanced_domain_loss 0 \
    --stem_channels 32 --checkpoint_every 100 --num_threads "$threads" --learning_rate 5e-4 --domain_replay_size 0 \
    "${v1_flags[@]}"
fi
phase3_notes=
if [ "$version" = v4 ] || [ "$version" = v5 ] || [ "$version" = v6 ]; then
  steps=6000
  phase3_notes=", from 4500 a class-balanced domain loss and a second cosine from 2e-4"
  "$root/build/training/superncn_train" features "${common[@]}" --run_dir "$run/stage1" --steps $steps \
    --batch_pairs 2 --domain_adaptation "$da" --reversal_weight "$second_reversal" --descriptor_loss "$descriptor_loss" \
    --domain_steps 3 --learning_rate 2e-4 --lr_decay_start 4500 --lr_final_fraction 0.25 --balanced_domain_loss 1 \
    --stem_channels 32 --checkpoint_every 100 --num_threads "$threads" --domain_replay_size 0 "${v1_flags[@]}"
fi
notes="$version stage 1: $steps steps x 2 pairs at 256x192, $descriptor_loss descriptor loss, reversal weight $reversal${second_reversal:+ then $second_reversal with 3 adversary steps and a cosine lr decay from step 3000}$phase3_notes"
if [ "$version" = v5 ] || [ "$version" = v6 ]; then
  # The confusion objective (DA) or the same steps without a domain classifier (DA=0), constant learning rate.
  v5_flags=(--batch_pairs 2 --domain_adaptation "$da" --domain_objective confusion --descriptor_loss "$descriptor_loss"
    --domain_steps 5 --domain_replay_size 256 --domain_replay_batch 32 --learning_rate 1e-4 --balanced_domain_loss 1
    --stem_channels 32 --checkpoint_every 100 --num_threads "$threads" --batch_norm 0 --detector_weight 1)
  confusion_notes=
  if [ "$da" = 1 ]; then
    "$root/build/training/superncn_train" features "${common[@]}" --run_dir "$run/stage1" --steps 6800 \
      --reversal_weight 2.0 "${v5_flags[@]}"
    confusion_notes=" with the confusion objective (weight 2.0 to 6800, then 4.0; 5 adversary steps on a replay of 256)"
  fi
  steps=8800
  "$root/build/training/superncn_train" features "${common[@]}" --run_dir "$run/stage1" --steps $steps \
    --reversal_weight 4.0 "${v5_flags[@]}"
  notes="$notes; then to 8800 at 1e-4$confusion_notes"
  if [ "$version" = v6 ]; then
    steps=10800
    "$root/build/training/superncn_train" features "${common[@]}" --run_dir "$run/stage1" --steps $steps \
      --reversal_weight 4.0 "${v5_flags[@]}"
    notes="$notes; then to 10800 with the same settings"
  fi
fi
fi  # v1 ... v6
"$root/build/training/superncn_train" nc "${common[@]}" --features_checkpoint "$run/stage1/stage1.pt" \
  --run_dir "$run/nc" --output_model "$run/$name.pt" --num_pairs 400 --steps 300 --batch 8 \
  --num_threads "$threads" \
  --notes "$notes, CPU"
plot=("/usr/bin/python3" "$root/util/plot_csv.py" log)
out=$root/models
[ "$reversal" = "$default_reversal" ] || out=$run
"${plot[@]}" "$run/stage1/log.csv" "$out/${name}_stage1_loss.png" --columns detector descriptor16 descriptor8 domain \
  --title "$name stage 1"
"${plot[@]}" "$run/nc/nc_log.csv" "$out/${name}_nc_loss.png" --columns loss score_positive score_negative \
  --title "$name stage 2 (NC)"
if [ "$reversal" = "$default_reversal" ]; then
  cp "$run/$name.pt" "$root/models/$name.pt"
  echo "wrote models/$name.pt and its loss plots"
else
  echo "experiment: $run/$name.pt (not shipped)"
fi

#!/usr/bin/env bash
# Stage 1 on a GPU machine, in one call (run there from the repository root, with gpu_carry/ carried; see
# scripts/gpu_prepare.sh): builds superncn_train_packed against PyTorch's bundled libtorch with CUDA, trains for at
# most TRAIN_SECONDS (default 330) and writes the run folder to $OUT/stage1 every minute: stage1.pt (weights), the
# Adam state in two halves, the domain classifier, state.json and log.csv, each file under 16 MB. Back here,
# `superncn_train nc --features_checkpoint <that folder>/stage1.pt ...` trains stage 2 on the CPU (minutes).
# Usage: bash scripts/gpu_train.sh [DA=1|0]
# With TRAIN_INIT_MODEL=models/superncn_v9.pt (a model file of the checkout) it fine-tunes that model instead: one
# phase, phase C's losses and frozen BatchNorm at 1e-4, 16 pairs a step, TRAIN_FINETUNE_STEPS (default 4000) or the
# whole time, with a fresh adversary (on the CPU, 1000 steps of 8 pairs so moved the domain probe away from chance,
# 0.405 -> 0.442: models/MODEL_CARD.md "Domain probe"; the default, the whole recipe, is the first thing to run).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=${OUT:?OUT must name the output folder}
da=${1:-1}
seconds=${TRAIN_SECONDS:-330}
[ -f "$root/gpu_carry/train_pack.pt" ] || { echo "error: gpu_carry/train_pack.pt missing (scripts/gpu_prepare.sh)" >&2; exit 1; }
torch_prefix=$(python3 -c 'import torch; print(torch.utils.cmake_prefix_path)')
nvidia-smi --query-gpu=name,memory.total --format=csv,noheader || true
build=/tmp/superncn-build-gpu
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DSUPERNCN_TORCH_ONLY=ON -DSUPERNCN_CUDA=ON \
  -DCMAKE_PREFIX_PATH="$torch_prefix" -DSUPERNCN_NLOHMANN_INCLUDE_DIR="$root/gpu_carry/include" -DSUPERNCN_CLI11_INCLUDE_DIR="$root/gpu_carry/include" > "$out/cmake.log" 2>&1 \
  || { tail -30 "$out/cmake.log"; exit 1; }
cmake --build "$build" --target superncn_train_packed -j "$(nproc)" > "$out/build.log" 2>&1 || { tail -40 "$out/build.log"; exit 1; }
# v9's stage-1 recipe (scripts/train.sh), 16 pairs a step instead of 2 (4): phase A, the detector alone (BatchNorm,
# from scratch, Adam 1e-3), for at most a quarter of the time; phase B in the same folder, all losses with the
# detector weighted 4, a cosine decay over its second half and, with DA, the confusion objective against an adversary
# with 5 extra steps on a replay of 256 images, for half of it; phase C, the last quarter, the same losses at a
# constant 1e-4 with the BatchNorm statistics frozen (the adversary then sees inference's features). The step counts
# are guesses at what the time allows (the log says what it did).
# Phases B and C: all losses, the detector weighted 4, and (DA) the confusion objective.
all_losses=(--detector_weight 4 --domain_adaptation "$da" --domain_objective confusion --reversal_weight 4.0
  --domain_steps 5 --domain_replay_size 256 --domain_replay_batch 32 --balanced_domain_loss 1)
detector_steps=${TRAIN_DETECTOR_STEPS:-1200}
steps=${TRAIN_STEPS:-5000}
final_steps=${TRAIN_FINAL_STEPS:-8000}
common=(--pack "$root/gpu_carry/train_pack.pt" --run_dir "$out/stage1" --device cuda --crop_width 256 --crop_height 192
  --batch_pairs 16 --batch_norm 1 --checkpoint_every 500 --checkpoint_every_seconds 60 --num_threads "$(nproc)"
  --seed 1)
if [ -n "${TRAIN_INIT_MODEL:-}" ]; then
  [ -f "$root/$TRAIN_INIT_MODEL" ] || { echo "error: TRAIN_INIT_MODEL $TRAIN_INIT_MODEL is not a file of the checkout" >&2; exit 1; }
  "$build/training/superncn_train_packed" "${common[@]}" --init_model "$root/$TRAIN_INIT_MODEL" \
    --steps "${TRAIN_FINETUNE_STEPS:-4000}" "${all_losses[@]}" --learning_rate 1e-4 --freeze_batch_norm 1 \
    --max_seconds "$seconds" 2>&1 | tee "$out/train_finetune.log" | grep -E "step [0-9]*00/|stopped|starts from|error"
  ls -la "$out/stage1"
  exit 0
fi
"$build/training/superncn_train_packed" "${common[@]}" --steps "$detector_steps" --learning_rate 1e-3 \
  --detector_weight 1 --descriptor_weight 0 --fine_descriptor_weight 0 --domain_adaptation 0 --max_seconds $((seconds / 4)) 2>&1 \
  | tee "$out/train_detector.log" | grep -E "step [0-9]*00/|stopped|error"
"$build/training/superncn_train_packed" "${common[@]}" --steps "$steps" "${all_losses[@]}" --learning_rate 1e-3 \
  --lr_decay_start "${TRAIN_DECAY_START:-$(((detector_steps + steps) / 2))}" --lr_final_fraction 0.05 \
  --max_seconds $((seconds / 2)) 2>&1 \
  | tee "$out/train.log" | grep -E "step [0-9]*00/|stopped|error"
"$build/training/superncn_train_packed" "${common[@]}" --steps "$final_steps" "${all_losses[@]}" --learning_rate 1e-4 \
  --freeze_batch_norm 1 --max_seconds $((seconds / 4)) 2>&1 \
  | tee "$out/train_frozen.log" | grep -E "step [0-9]*00/|stopped|error"
ls -la "$out/stage1"

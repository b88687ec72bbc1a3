#!/usr/bin/env bash
# Stage 1 on a GPU machine, in one call (run there from the repository root, with gpu_carry/ carried; see
# scripts/gpu_prepare.sh): builds superncn_train_packed against PyTorch's bundled libtorch with CUDA, trains for at
# most TRAIN_SECONDS (default 330) and writes the run folder to $OUT/stage1 every minute: stage1.pt (weights), the
# Adam state in two halves, the domain classifier, state.json and log.csv, each file under 16 MB. Back here,
# `superncn_train nc --features_checkpoint <that folder>/stage1.pt ...` trains stage 2 on the CPU (minutes).
# Usage: bash scripts/gpu_train.sh [DA=1|0]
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
  -DCMAKE_PREFIX_PATH="$torch_prefix" -DSUPERNCN_NLOHMANN_INCLUDE_DIR="$root/gpu_carry/include" > "$out/cmake.log" 2>&1 \
  || { tail -30 "$out/cmake.log"; exit 1; }
cmake --build "$build" --target superncn_train_packed -j "$(nproc)" > "$out/build.log" 2>&1 || { tail -40 "$out/build.log"; exit 1; }
# v4's stage-1 recipe (InfoNCE losses; with DA a class-balanced domain loss, reversal 3.0, 3 extra adversary steps),
# 16 pairs a step instead of 2; the steps are a guess at what the time allows (the log says what it did).
"$build/training/superncn_train_packed" --pack "$root/gpu_carry/train_pack.pt" --run_dir "$out/stage1" --device cuda \
  --steps "${TRAIN_STEPS:-3000}" --batch_pairs 16 --crop_width 256 --crop_height 192 --learning_rate 5e-4 \
  --lr_decay_start "${TRAIN_DECAY_START:-2000}" --lr_final_fraction 0.1 --domain_adaptation "$da" --reversal_weight 3.0 \
  --domain_steps 3 --balanced_domain_loss 1 --checkpoint_every 500 --checkpoint_every_seconds 60 \
  --max_seconds "$seconds" --num_threads "$(nproc)" --seed 1 2>&1 | tee "$out/train.log" | grep -E "step [0-9]*00/|stopped|error"
ls -la "$out/stage1"

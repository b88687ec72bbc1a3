#!/usr/bin/env bash
# Prepares what a GPU machine needs for scripts/gpu_train.sh (it has CUDA, CMake and PyTorch, but no C++ OpenCV, no
# package installs and no ../shared): gpu_carry/train_pack.pt, the training images packed with libtorch (< 40 MiB),
# and gpu_carry/include/nlohmann and CLI, the header-only JSON and flags libraries. gpu_carry/ is git-ignored: the device call carries it.
# Usage: scripts/gpu_prepare.sh   (from the repository root, after scripts/build.sh)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
data=${SUPERNCN_TRAIN_DATA:-$root/../shared/data/train}
mkdir -p "$root/gpu_carry/include"
cp -r /usr/include/nlohmann /usr/include/CLI "$root/gpu_carry/include/"
# The training folders of scripts/train.sh: courbevoie and the seeded 10 % of the photos stay held out.
webcams=()
for d in "$data"/webcam/*/; do
  case "$d" in */courbevoie/) ;; *) webcams+=("${d%/}") ;; esac
done
"$root/build/training/superncn_train" pack --photo_dirs "$data/photos" --webcam_dirs "${webcams[@]}" \
  --width 288 --height 216 --max_keypoints 150 --output "$root/gpu_carry/train_pack.pt"
du -sh "$root/gpu_carry"

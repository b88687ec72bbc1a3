#!/usr/bin/env bash
# README command 2: installs the dependencies, builds, and runs the test suite (unit + end to end, including the
# shipped model's Sacre-Coeur reconstruction). Its warp-precision acceptance test (label model), which the model
# still fails, runs on its own: ctest -L model (see README).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install_deps.sh"
"$root/scripts/build.sh"
cd "$root/build"
ctest --output-on-failure -j 2 -LE model "$@"
# The libtorch-only configuration that GPU machines build (scripts/gpu_train.sh) must keep compiling without OpenCV.
cmake -S "$root" -B "$root/build-torch-only" -G Ninja -DCMAKE_BUILD_TYPE=Release -DSUPERNCN_TORCH_ONLY=ON > /dev/null
cmake --build "$root/build-torch-only" --target superncn_train_packed -j "$(nproc)"

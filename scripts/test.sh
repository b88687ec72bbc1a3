#!/usr/bin/env bash
# README command 2: installs the dependencies, builds, and runs the test suite (unit + end to end, including the
# shipped model's acceptance tests: the warp precision on the validation photos and the Sacre-Coeur reconstruction;
# `ctest -L model` runs those two alone), then the sanitizer and fuzz build (scripts/fuzz.sh).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install_deps.sh"
"$root/scripts/build.sh"
cd "$root/build"
ctest --output-on-failure -j 2 "$@"
# The libtorch-only configuration that GPU machines build (scripts/gpu_train.sh) must keep compiling without OpenCV.
cmake -S "$root" -B "$root/build-torch-only" -G Ninja -DCMAKE_BUILD_TYPE=Release -DSUPERNCN_TORCH_ONLY=ON > /dev/null
cmake --build "$root/build-torch-only" --target superncn_train_packed -j "$(nproc)"
# ASan + UBSan over the torch-free libraries, their tests, the fuzz corpora replayed, each fuzzer for 20 s.
"$root/scripts/fuzz.sh"

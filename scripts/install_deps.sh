#!/usr/bin/env bash
# Installs every dependency of the project from Debian packages. Idempotent: installs only what is missing.
set -euo pipefail
packages=(
  build-essential cmake ninja-build pkg-config git
  libtorch-dev            # libtorch 1.13 (CPU): the network, training and inference
  libopencv-dev libopencv-contrib-dev  # image I/O, warps, baselines (SIFT, AKAZE, ORB), RANSAC
  libceres-dev libeigen3-dev
  libsqlite3-dev sqlite3  # the COLMAP database
  libjemalloc-dev         # the executables' allocator: the encoder's large buffers reused, not faulted in again
  libgtest-dev            # tests
  libhdf5-dev             # hloc's features.h5 / matches.h5
  libcli11-dev            # command-line flags
  nlohmann-json3-dev      # model metadata, reports
  libexif-dev             # EXIF focal length, as COLMAP's ImageReader
  libjpeg-dev             # corrupt / truncated JPEGs are refused (libjpeg's warnings)
  pybind11-dev python3-dev python3-numpy python3-pytest  # the Python module (python/) and its tests
  python3-matplotlib      # the plots (util/plot_csv.py): report, loss curves, benchmarks
  colmap                  # verification and mapping (3.8 on Debian 12)
  clang libclang-rt-dev   # the sanitizer and fuzz build (scripts/fuzz.sh: ASan, UBSan, libFuzzer)
  clang-format            # the sources kept as .clang-format writes them (ctest layout/clang_format)
  slurm-wlm               # the Slurm example's test: a one-node cluster (examples/slurm/, tests/slurm/)
  time                    # GNU time: the benchmarks' peak memory (bench/)
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install_deps: all ${#packages[@]} packages are installed"
  exit 0
fi
echo "install_deps: installing ${missing[*]}"
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"

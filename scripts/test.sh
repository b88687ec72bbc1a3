#!/usr/bin/env bash
# README command 2: installs the dependencies, builds, and runs the whole test suite (unit + end to end).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install_deps.sh"
"$root/scripts/build.sh"
cd "$root/build"
ctest --output-on-failure -j 2 "$@"

#!/usr/bin/env bash
# README command 2: installs the dependencies, builds, and runs the test suite (unit + end to end). The shipped
# model's acceptance tests (label model) run on their own: ctest -L model (see README).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install_deps.sh"
"$root/scripts/build.sh"
cd "$root/build"
ctest --output-on-failure -j 2 -LE model "$@"

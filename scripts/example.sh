#!/usr/bin/env bash
# README command 1: installs the dependencies, builds, and runs the example on its own synthetic data.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install_deps.sh"
"$root/scripts/build.sh"
"$root/examples/run_example.sh" "$root/build" "${1:-$root/build/example}"

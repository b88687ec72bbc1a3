#!/usr/bin/env bash
# The whole evaluation in one command: relative pose, cross-condition homographies and reconstructions for SuperNCN,
# its ablations and the baselines -> bench/results/<date>/REPORT.md with PNG plots and per-pair CSVs.
# Usage: bench/run_eval.sh [OUTPUT_DIR] [extra superncn_eval flags, e.g. --protocols pose]
# Needs ../shared/data (or SUPERNCN_SHARED_DATA_DIR) and a build (made with scripts/build.sh when missing).
# About 32 minutes on 2 cores.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${SUPERNCN_BUILD_DIR:-$root/build}
data=${SUPERNCN_SHARED_DATA_DIR:-$root/../shared/data}
out=${1:-$root/bench/results/$(date -u +%F)}
[ $# -gt 0 ] && shift
[ -x "$build/bench/superncn_eval" ] || bash "$root/scripts/build.sh"
[ -d "$data/eval" ] || { echo "error: $data/eval not found (set SUPERNCN_SHARED_DATA_DIR)" >&2; exit 1; }
extra=()
[ -f "$root/models/superncn_v9_noda.pt" ] && extra+=(--weights_noda "$root/models/superncn_v9_noda.pt")
mkdir -p "$out"
"$build/bench/superncn_eval" --data_dir "$data" --output_dir "$out" --work_dir "$build/eval_work" \
  --weights "$root/models/superncn_v9.pt" "${extra[@]}" "$@" 2>&1 | tee "$out/eval.log"

#!/usr/bin/env bash
# The whole evaluation in one command: relative pose, cross-condition homographies and reconstructions ->
# bench/results/<date>/REPORT.md with PNG plots and per-pair CSVs. First at the shipped size (1600 px, the size
# superncn_colmap_match uses) for what users run: the shipped pipeline, refined and not, beside COLMAP's SIFT at the
# same size; then the ablations and the other baselines at 512 px (cheaper; the paper's comparisons) into
# <dir>/512px (SUPERNCN_EVAL_ABLATIONS=0 skips them).
# The shipped run uses the default model; the 512 px run v9 (superncn_v9.pt) with its 8 adaptation warps (the
# earlier defaults), beside its no-domain-adaptation twin of the same schedule.
# Usage: bench/run_eval.sh [OUTPUT_DIR] [extra superncn_eval flags for both runs, e.g. --protocols pose]
# Needs ../shared/data (or SUPERNCN_SHARED_DATA_DIR) and a build (made with scripts/build.sh when missing).
# About 100 minutes on 2 cores at the shipped size (2026-12-24, with other jobs on the cores), and 32 more for the
# 512 px run.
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
# The shipped size and methods, unless the extra flags name their own.
shipped=()
for flag in --max_image_size:1600 --reconstruction_image_size:1600 "--methods:superncn superncn_refined colmap_sift"; do
  name=${flag%%:*}
  if [[ " $* " != *" $name "* ]]; then
    read -r -a values <<< "${flag#*:}"
    shipped+=("$name" "${values[@]}")
  fi
done
mkdir -p "$out"
"$build/bench/superncn_eval" --data_dir "$data" --output_dir "$out" --work_dir "$build/eval_work" \
  "${shipped[@]}" "$@" 2>&1 | tee "$out/eval.log"
if [ "${SUPERNCN_EVAL_ABLATIONS:-1}" != 0 ]; then
  mkdir -p "$out/512px"
  "$build/bench/superncn_eval" --data_dir "$data" --output_dir "$out/512px" --work_dir "$build/eval_work_512" \
    --weights "$root/models/superncn_v9.pt" --base_preset adapted "${extra[@]}" "$@" 2>&1 | tee "$out/512px/eval.log"
fi

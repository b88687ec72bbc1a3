#!/usr/bin/env bash
# Per-resolution cost of SuperNCN on one pair (issue 24): encoder, k-NN candidate search, NC, merge, per pair, peak
# RSS and matches, with COLMAP's CPU SIFT (feature_extractor + exhaustive_matcher) on the same pair beside it. One
# process per row, so each row's peak RSS is its own. Sparse NC at every size, the dense path where it fits (<= 1024).
# The pair is validation data (strecha_entry-P10's 2048x1365 views); the 3072 row needs larger originals and takes
# eval/strecha's fountain-P11 (3072x2048) for time and memory only (nothing is chosen on either).
# Usage: bench/pair_benchmark.sh BUILD_DIR OUT_FILE [SIZES...]
set -euo pipefail
build=$1
out=$2
shift 2
sizes=${*:-640 1024 1600 1920 2048 3072}
data=$(cd "$(dirname "$0")/../../shared/data" && pwd)
a=$data/train/multiview/strecha_entry-P10/images_2048/0004.jpg
b=$data/train/multiview/strecha_entry-P10/images_2048/0005.jpg
a_3072=$data/eval/strecha/fountain-P11/images/0004.jpg
b_3072=$data/eval/strecha/fountain-P11/images/0005.jpg
bench=$build/bench/superncn_pair_benchmark
{
  echo "# Pair benchmark ($(date -u +%F), $(nproc) cores, libtorch CPU, 2 threads, shipped model and defaults)"
  echo
  echo "Pair: train/multiview/strecha_entry-P10 0004-0005 (2048x1365, resized to each size; the 3072 row: eval/strecha"
  echo "fountain-P11 0004-0005 at 3072x2048, time and memory only). Per image:"
  echo "decode + resize + encoder (with the default keypoint adaptation); per pair: k-NN + NC + merge (without COLMAP's"
  echo "verification, which SIFT's match column includes), the median of 3 runs of the pair. Command:"
  echo "\`bench/pair_benchmark.sh build OUT\`."
  echo
} > "$out"
header=""
for size in $sizes; do
  for mode in sparse dense; do
    if [[ $mode == dense && $size -gt 1024 ]]; then continue; fi
    if [[ $size -gt 2048 ]]; then pair=(--image_a "$a_3072" --image_b "$b_3072"); else pair=(--image_a "$a" --image_b "$b"); fi
    "$bench" "${pair[@]}" --sizes "$size" --consensus "$mode" $header | tee -a "$out"
    header=--no_header
  done
done
{
  echo
  echo "Where the encoder's time goes (one forward pass without keypoint adaptation, BatchNorm folded into the convs"
  echo "as the matcher loads it, and before the fold; convs alone: each conv of the network timed by itself with its"
  echo "shapes; references: a 3x3 conv and a GEMM measured in the same process):"
  echo
} >> "$out"
"$bench" --image_a "$a" --image_b "$b" --sizes $sizes --throughput | tee -a "$out"  # synthetic input at 3:2

#!/usr/bin/env bash
# Retrieval pairs, measured (issue 23):
#  1. choose the pooling on train/: a pooled collection of the multi-view scenes, 8 frames of each webcam and the
#     landmarks of phototourism_sample, scored by scene labels (mAP, P@5);
#  2. report on sfm/ + eval/strecha pooled (each scene a distractor for the others): an exhaustive run, the share of
#     its verified pairs (>= 15 inliers) that retrieval@K finds, and the reconstructions of exhaustive vs
#     retrieval@10 (the same matches, imported for those pairs only).
# Usage: bench/retrieval_eval.sh BUILD_DIR OUT_DIR [MAX_IMAGE_SIZE (default 480)]
set -euo pipefail
build=$1
out=$2
size=${3:-480}
data=$(cd "$(dirname "$0")/../../shared/data" && pwd)
match=$build/colmap_plugin/superncn_colmap_match
mkdir -p "$out"

link_all() {  # link_all SCENE FOLDER DEST [EVERY_NTH]
  local i=0
  for f in $(ls "$2"); do
    if [ $((i % ${4:-1})) -eq 0 ]; then ln -sf "$2/$f" "$3/$1__$f"; fi
    i=$((i + 1))
  done
}
train=$out/train_images
rm -rf "$train"
mkdir -p "$train"
for s in strecha_castle-P30 strecha_entry-P10 nle_tower; do link_all "$s" "$data/train/multiview/$s/images" "$train"; done
for w in chamonix courbevoie mexico panorama stlouis; do link_all "webcam-$w" "$data/train/webcam/$w" "$train" 5; done
for f in "$data"/train/multiview/phototourism_sample/images/*.jpg; do
  b=$(basename "$f")
  ln -sf "$f" "$train/${b%_*_*}__$b"  # the landmark's name is the file's prefix
done
"$match" --stage extract --database_path "$out/train.db" --image_path "$train" --max_image_size "$size" \
  --skip_verification > "$out/train_extract.log" 2>&1
"$build/bench/superncn_retrieval_eval" --features_path "$out/train.features.h5" | tee "$out/train_retrieval.md"

pool=$out/sfm_images
rm -rf "$pool"
mkdir -p "$pool"
for s in hloc_sacre_coeur openmvg_sceaux_castle opensfm_berlin opensfm_lund; do link_all "$s" "$data/sfm/$s/images" "$pool"; done
for s in fountain-P11 Herz-Jesus-P8; do link_all "strecha-$s" "$data/eval/strecha/$s/images" "$pool"; done
/usr/bin/time -v "$match" --database_path "$out/exhaustive.db" --image_path "$pool" --max_image_size "$size" \
  --reconstruct --output_path "$out/exhaustive_sparse" > "$out/exhaustive.log" 2> "$out/exhaustive.time"
"$build/bench/superncn_retrieval_eval" --features_path "$out/exhaustive.features.h5" \
  --database_path "$out/exhaustive.db" | tee "$out/sfm_retrieval.md"
# retrieval@10: the same features and matches, imported for the retrieval pairs only.
"$match" --stage import --pairing retrieval --num_neighbours 10 --database_path "$out/retrieval10.db" \
  --image_path "$pool" --max_image_size "$size" --features_path "$out/exhaustive.features.h5" \
  --matches_path "$out/exhaustive.matches.h5" --reconstruct --output_path "$out/retrieval10_sparse" \
  > "$out/retrieval10.log" 2>&1
grep -A12 "Reconstruction\|registered" "$out/exhaustive.log" "$out/retrieval10.log" | tee "$out/reconstructions.txt"

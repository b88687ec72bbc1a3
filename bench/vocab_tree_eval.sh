#!/usr/bin/env bash
# COLMAP's vocab_tree_matcher beside SuperNCN's retrieval pairs (issue 23): a vocabulary tree built by
# `colmap vocab_tree_builder` on the SIFT features of the train/ pooled collection (Debian ships no tree), then
# `vocab_tree_matcher` with K = 5, 10, 20 on the sfm/ + strecha pooled collection. Scored like
# superncn_retrieval_eval: the share of the pairs that SuperNCN's exhaustive run verified (>= 15 inliers) among the
# pairs the vocabulary tree retrieves. Run bench/retrieval_eval.sh first (its OUT_DIR has both collections).
# Usage: bench/vocab_tree_eval.sh OUT_DIR_OF_RETRIEVAL_EVAL [NUM_VISUAL_WORDS (default 16384)]
set -euo pipefail
out=$1
words=${2:-16384}
sift=(--SiftExtraction.use_gpu 0 --SiftExtraction.max_image_size 480 --ImageReader.single_camera 0)
rm -f "$out/vt_train.db" "$out/tree.bin"
colmap feature_extractor --database_path "$out/vt_train.db" --image_path "$out/train_images" "${sift[@]}" > /dev/null
colmap vocab_tree_builder --database_path "$out/vt_train.db" --vocab_tree_path "$out/tree.bin" \
  --num_visual_words "$words" > "$out/vt_build.log" 2>&1
# Pairs of image names (sorted within the pair) of a table's rows with >= MIN rows.
name_pairs() {
  sqlite3 "$1" "SELECT CASE WHEN a.name < b.name THEN a.name || ' ' || b.name ELSE b.name || ' ' || a.name END
                FROM $2 t JOIN images a ON a.image_id = t.pair_id / 2147483647
                          JOIN images b ON b.image_id = t.pair_id % 2147483647 WHERE t.rows >= $3" | sort
}
name_pairs "$out/exhaustive.db" two_view_geometries 15 > "$out/verified_pairs.txt"
verified=$(wc -l < "$out/verified_pairs.txt")
echo "| K | vocab tree: recall of the $verified verified pairs (pairs matched) |"
echo "|---|---|"
for k in 5 10 20; do
  db=$out/vt_sfm_$k.db
  rm -f "$db"
  colmap feature_extractor --database_path "$db" --image_path "$out/sfm_images" "${sift[@]}" > /dev/null
  colmap vocab_tree_matcher --database_path "$db" --SiftMatching.use_gpu 0 \
    --VocabTreeMatching.vocab_tree_path "$out/tree.bin" --VocabTreeMatching.num_images "$((k + 1))" > /dev/null
  name_pairs "$db" matches 0 > "$out/vt_pairs_$k.txt"
  found=$(comm -12 "$out/verified_pairs.txt" "$out/vt_pairs_$k.txt" | wc -l)
  awk -v f="$found" -v v="$verified" -v k="$k" -v p="$(wc -l < "$out/vt_pairs_$k.txt")" \
    'BEGIN { printf "| %d | %.3f (%d) |\n", k, f / v, p }'
done

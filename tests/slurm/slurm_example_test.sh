#!/usr/bin/env bash
# Runs examples/slurm/submit.sh for real on the one-node Slurm of start_slurm.sh (the ctest fixture) and checks
# that the sharded run's database equals a single-process run's: images, keypoints, matches, verified geometries.
# Six synthetic views at 320 px, three shards; both runs pin --num_threads 1 and COLMAP's threads (1, the default).
# Exit 77 (skipped) without Slurm, except under CI=true, where that fails.
# Usage: tests/slurm/slurm_example_test.sh BUILD_DIR SOURCE_DIR SLURM_DIR
set -euo pipefail
build=$1
source=$2
slurm=$3
if [ ! -f "$slurm/env" ]; then
  if [ "${CI:-}" = true ]; then echo "FAIL: CI=true but Slurm did not start (see start_slurm.sh's output)"; exit 1; fi
  echo "SKIP: no Slurm (start_slurm.sh did not start it)"
  exit 77
fi
# shellcheck source=/dev/null
. "$slurm/env"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$build/examples/superncn_make_synthetic_scene" --output_path "$work/images" --num_views 6 --width 320 --height 240 \
  > /dev/null
flags=(--image_path "$work/images" --max_image_size 320 --num_threads 1 --colmap_threads 1)

mkdir -p "$work/one" "$work/sharded"
"$build/colmap_plugin/superncn_colmap_match" --database_path "$work/one/db.db" "${flags[@]}" > "$work/one.log" 2>&1 ||
  { echo "FAIL: the single-process run failed:"; tail -n 20 "$work/one.log"; exit 1; }
timeout 300 "$source/examples/slurm/submit.sh" --shards 3 --cpus 1 --mem 2G --wait --log_dir "$work/logs" \
  --binary "$build/colmap_plugin/superncn_colmap_match" -- --database_path "$work/sharded/db.db" "${flags[@]}" ||
  { echo "FAIL: the Slurm run failed; its logs:"; tail -n 20 "$work/logs/"*; exit 1; }

ls "$work/sharded"
shard_files=$(ls "$work/sharded" | grep -c 'shard-[123]-of-3\.h5$' || true)
[ "$shard_files" -eq 9 ] ||
  { echo "FAIL: expected 3 features, 3 matches and 3 refined shard files, found $shard_files"; exit 1; }
dump() {
  sqlite3 "$1" "SELECT name, camera_id FROM images ORDER BY name;
                SELECT i.name, k.rows, hex(k.data) FROM keypoints k JOIN images i USING (image_id) ORDER BY i.name;
                SELECT pair_id, rows, hex(data) FROM matches ORDER BY pair_id;
                SELECT pair_id, rows, config, hex(data) FROM two_view_geometries ORDER BY pair_id;"
}
dump "$work/one/db.db" > "$work/one.txt"
dump "$work/sharded/db.db" > "$work/sharded.txt"
images=$(sqlite3 "$work/sharded/db.db" "SELECT count(*) FROM images")
pairs=$(sqlite3 "$work/sharded/db.db" "SELECT count(*) FROM matches")
verified=$(sqlite3 "$work/sharded/db.db" "SELECT count(*) FROM two_view_geometries WHERE rows > 0")
echo "sharded run: $images images, $pairs pairs with matches, $verified verified"
[ "$images" -eq 6 ] && [ "$pairs" -eq 15 ] || { echo "FAIL: expected 6 images and 15 pairs"; exit 1; }
[ "$verified" -ge 1 ] || { echo "FAIL: no pair verified"; exit 1; }
if ! cmp -s "$work/one.txt" "$work/sharded.txt"; then
  echo "FAIL: the sharded database differs from the single-process one:"
  diff <(cut -c1-120 "$work/one.txt") <(cut -c1-120 "$work/sharded.txt") | head -20
  exit 1
fi
# A failed extract task keeps the import from running (Slurm cancels it): --wait must say so, not exit 0.
set +e
timeout 120 "$source/examples/slurm/submit.sh" --shards 2 --cpus 1 --mem 2G --wait --log_dir "$work/failed_logs" \
  --binary "$build/colmap_plugin/superncn_colmap_match" -- --database_path "$work/failed/db.db" \
  --image_path "$work/no_such_folder" > "$work/failed.log" 2>&1
rc=$?
set -e
[ "$rc" -ne 0 ] && grep -q "the import never ran" "$work/failed.log" ||
  { echo "FAIL: a run whose extract tasks failed exited $rc:"; cat "$work/failed.log"; exit 1; }
[ ! -e "$work/failed/db.db" ] || { echo "FAIL: the failed run left a database"; exit 1; }
echo "PASS: the Slurm run's database equals the single-process run's; a failed task fails --wait"

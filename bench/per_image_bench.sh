#!/usr/bin/env bash
# Per image at the shipped size beside COLMAP SIFT (issue 35's per-image table): strecha_entry-P10's first VIEWS
# views of images_2048 (2048x1365, so both see 1600 px), back to back on the same cores: `superncn_colmap_match
# --stage extract` at the shipped defaults (the one-pass model, SIFT, the refinement's conv2 samples and windows),
# the same without the windows (`--refinement_patches 0`), v9 with its 8 adaptation warps (`--weights
# superncn_v9.pt --preset adapted`, the earlier defaults; PER_IMAGE_ADAPTED=0 leaves it out, 40 s a round), with
# OTHER_WEIGHTS also the defaults with that model (another keypoint branch, say), and COLMAP's CPU
# `feature_extractor` at 1600 px. Wall seconds and peak RSS (/usr/bin/time). The rows run in turn REPEATS times
# (PER_IMAGE_REPEATS, default 3): this machine's speed drifts by up to 1.6x within an hour, so each round's ratios
# to that round's COLMAP run are what compare; the table gives medians and the ratios' range. Each row's start (its
# command rerun with every image extracted) is paid once a run; the marginal columns leave it out. Validation data
# only. Writes OUT_DIR/PER_IMAGE.md.
# Usage: bench/per_image_bench.sh BUILD_DIR OUT_DIR [VIEWS] [OTHER_WEIGHTS]
set -euo pipefail
build=$1
out=$2
views=${3:-7}
other_weights=${4:-}
data=$(cd "$(dirname "$0")/../../shared/data" && pwd)
rm -rf "$out/images" "$out"/db_* "$out"/sift.db
mkdir -p "$out/images"
for f in $(ls "$data/train/multiview/strecha_entry-P10/images_2048" | head -n "$views"); do
  ln -s "$data/train/multiview/strecha_entry-P10/images_2048/$f" "$out/images/$f"
done
repeats=${PER_IMAGE_REPEATS:-3}
declare -A wall rss
# Runs a command under /usr/bin/time; its wall seconds and peak RSS (GB) go to wall[$1,$2], rss[$1] (the largest).
# A name ending in _start reruns its row's command on that row's files, every image in them already: the process
# start (for SuperNCN libtorch's operator registration, ~0.4-0.7 s here, and the model load), paid once a run.
measure() {
  local name=$1 round=$2 kb seconds
  shift 2
  [[ $name == *_start ]] || rm -f "$out/db_$name".* "$out/sift.db"
  /usr/bin/time -f "%e %M" -o "$out/$name.time" "$@" > "$out/$name.log" 2>&1
  read -r seconds kb < "$out/$name.time"
  wall[$name,$round]=$seconds
  rss[$name]=$(awk -v k="$kb" -v r="${rss[$name]:-0}" 'BEGIN { g = k / 1048576; printf "%.2f", (g > r ? g : r) }')
}
extract=("$build/colmap_plugin/superncn_colmap_match" --image_path "$out/images" --stage extract)
sift=(colmap feature_extractor --database_path "$out/sift.db" --image_path "$out/images" --SiftExtraction.use_gpu 0
  --SiftExtraction.max_image_size 1600)
rows="superncn no_windows"
[[ ${PER_IMAGE_ADAPTED:-1} == 1 ]] && rows="$rows adapted"
[[ -n $other_weights ]] && rows="$rows other"
for round in $(seq "$repeats"); do
  # COLMAP first, then the shipped command right after it: the pair the table's ratios compare.
  measure colmap "$round" "${sift[@]}"
  measure colmap_start "$round" "${sift[@]}"
  measure superncn "$round" "${extract[@]}" --database_path "$out/db_superncn.db"
  measure superncn_start "$round" "${extract[@]}" --database_path "$out/db_superncn.db"
  measure no_windows "$round" "${extract[@]}" --database_path "$out/db_no_windows.db" --refinement_patches 0
  if [[ $rows == *adapted* ]]; then
    measure adapted "$round" "${extract[@]}" --database_path "$out/db_adapted.db" --weights superncn_v9.pt \
      --preset adapted
  fi
  if [[ -n $other_weights ]]; then
    measure other "$round" "${extract[@]}" --database_path "$out/db_other.db" --weights "$other_weights"
  fi
done
# Row $1 over the rounds: "wall per-image ratio ratio-low ratio-high marginal marginal-low marginal-high" (medians
# but for the ranges): per image and the marginal ratio without the process start (wall - start) / views, each
# round's against that round's COLMAP.
summarise() {
  local name=$1 round start=superncn_start
  [[ $name == colmap ]] && start=colmap_start
  for round in $(seq "$repeats"); do
    echo "${wall[$name,$round]} ${wall[$start,$round]} ${wall[colmap,$round]} ${wall[colmap_start,$round]}"
  done |
    awk -v n="$views" '{ w[NR] = $1; p[NR] = ($1 - $2) / n; r[NR] = $1 / $3; m[NR] = ($1 - $2) / ($3 - $4) }
      function median(a, k,   b, i, j, t) {
        for (i = 1; i <= k; ++i) b[i] = a[i]
        for (i = 2; i <= k; ++i) for (j = i; j > 1 && b[j - 1] > b[j]; --j) { t = b[j]; b[j] = b[j - 1]; b[j - 1] = t }
        return k % 2 ? b[(k + 1) / 2] : (b[k / 2] + b[k / 2 + 1]) / 2
      }
      function lowest(a, k,   i, x) { x = a[1]; for (i = 2; i <= k; ++i) if (a[i] < x) x = a[i]; return x }
      function highest(a, k,   i, x) { x = a[1]; for (i = 2; i <= k; ++i) if (a[i] > x) x = a[i]; return x }
      END { k = NR
            printf "%s %s %s %s %s %s %s %s\n", median(w, k), median(p, k), median(r, k), lowest(r, k), highest(r, k),
              median(m, k), lowest(m, k), highest(m, k) }'
}
{
  echo "# Per image at 1600 px ($(date -u +%F), $(nproc) cores)"
  echo
  echo "strecha_entry-P10, $views views of images_2048 (2048x1365), each extracted at 1600 px, back to back; $repeats rounds"
  echo "of every row in turn, each ratio against its round's COLMAP run (this machine's speed drifts by up to 1.6x"
  echo "within an hour; the ratios hold better). Wall seconds include the process start, the model load, decoding and"
  echo "the file writes; the start (the same command rerun with every image extracted: for SuperNCN mostly libtorch's"
  echo "operator registration) is paid once a run, so the marginal columns leave it out: (wall - start) / views."
  echo "Command: \`bench/per_image_bench.sh build OUT $views${other_weights:+ $other_weights}\`."
  echo
  echo "| | wall ($views images) | against COLMAP SIFT | per image without the start | against COLMAP SIFT | peak RSS GB |"
  echo "|---|---|---|---|---|---|"
  for name in $rows colmap; do
    case $name in
      superncn) label="\`superncn_colmap_match --stage extract\` (shipped: the one-pass model, SIFT, conv2 samples and windows)" ;;
      no_windows) label="the same, \`--refinement_patches 0\` (no windows)" ;;
      adapted) label="the same, \`--weights superncn_v9.pt --preset adapted\` (8 adaptation warps)" ;;
      other) label="the defaults with \`--weights $(basename "$other_weights")\`" ;;
      colmap) label="\`colmap feature_extractor\` (CPU, 1600 px)" ;;
    esac
    read -r w p ratio lo hi m mlo mhi <<< "$(summarise "$name")"
    awk -v l="$label" -v w="$w" -v p="$p" -v r="${rss[$name]}" -v q="$ratio" -v lo="$lo" -v hi="$hi" -v m="$m" \
      -v mlo="$mlo" -v mhi="$mhi" \
      'BEGIN { printf "| %s | %.1f s | %.2fx (%.2f-%.2f) | %.2f s | %.2fx (%.2f-%.2f) | %s |\n", l, w, q, lo, hi, p, m, mlo, mhi, r }'
  done
  echo
  echo "Each round's wall seconds ($rows colmap; the starts of SuperNCN and COLMAP):"
  for round in $(seq "$repeats"); do
    line="round $round:"
    for name in $rows colmap; do line="$line ${wall[$name,$round]}"; done
    echo "- $line; starts ${wall[superncn_start,$round]} / ${wall[colmap_start,$round]}"
  done
} > "$out/PER_IMAGE.md"
cat "$out/PER_IMAGE.md"

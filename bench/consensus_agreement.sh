#!/usr/bin/env bash
# Sparse against dense NC on validation pairs at 1024 px (issue 24): the share of the dense path's mutual cell matches
# the sparse path finds, for k = 10 and 20. Pairs: consecutive views of train/multiview/strecha_entry-P10 (real 3D)
# and every 6th image of train/webcam/courbevoie, consecutive (day, dusk, night, seasons).
# Usage: bench/consensus_agreement.sh BUILD_DIR OUT_FILE
set -euo pipefail
build=$1
out=$2
data=$(cd "$(dirname "$0")/../../shared/data/train" && pwd)
tool=$build/bench/superncn_consensus_agreement
{
  echo "# Sparse vs dense neighbourhood consensus at 1024 px ($(date -u +%F), $(nproc) cores, shipped model)"
  echo
  echo "Cell matches: the mutual best cells of each path, before the keypoint merge. \"dense matches at sparse"
  echo "sites\": the share of the dense path's matches that are sites of the sparse volume (what the sparse path can"
  echo "reach); \"better half\": the dense matches with the higher half of scores. Command: \`bench/consensus_agreement.sh\`."
  echo
  echo "## strecha_entry-P10 (consecutive views)"
  echo
} > "$out"
"$tool" --images "$data"/multiview/strecha_entry-P10/images/*.jpg --consensus_neighbours 10 20 | tee -a "$out"
printf '\n## courbevoie (every 6th image, consecutive)\n\n' >> "$out"
mapfile -t webcam < <(ls "$data"/webcam/courbevoie/*.jpg | awk 'NR % 6 == 1')
"$tool" --images "${webcam[@]}" --consensus_neighbours 10 20 | tee -a "$out"

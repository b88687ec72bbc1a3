#!/usr/bin/env bash
# cmake --install into a fresh prefix, then what a user of the install does: the commands and the model are there, a
# program outside the tree builds with find_package(superncn) and extracts an image with the installed model, and
# the Python module imports from the prefix's site directory and finds that model without being told.
# Usage: install_test.sh BUILD_DIR WORK_DIR IMAGE
set -euo pipefail
build=$1 work=$2 image=$3
if [ ! -f "$image" ]; then
  [ "${CI:-}" = "true" ] && { echo "CI=true but $image is missing"; exit 1; }
  echo "$image is absent: skipping"; exit 77
fi
rm -rf "$work" && mkdir -p "$work"
trap 'rm -rf "$work"' EXIT
prefix=$work/prefix
cmake --install "$build" --prefix "$prefix" > "$work/install.log"
for f in bin/superncn_colmap_match bin/superncn_import bin/superncn_show_matches share/superncn/models/superncn_v9.pt \
         share/superncn/models/superncn_v9_one_pass_v2.pt share/superncn/models/MODEL_CARD.md \
         include/superncn/matcher/superncn_matcher.h \
         lib/cmake/superncn/superncnConfig.cmake share/superncn/plot_csv.py; do
  [ -e "$prefix/$f" ] || { echo "not installed: $f"; exit 1; }
done
# The consumer: configured against the prefix alone (no source tree on its include path).
cmake -S "$(dirname "$0")/consumer" -B "$work/consumer" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$prefix" > "$work/consumer.log"
cmake --build "$work/consumer" >> "$work/consumer.log"
out=$("$work/consumer/extract_one" "$image" "$prefix/share/superncn/models/superncn_v9.pt")
echo "$out"
grep -q "^model superncn_v9.pt" <<< "$out" || { echo "the installed model was not loaded"; exit 1; }
n=$(sed -n 's/^keypoints //p' <<< "$out")
[ "$n" -gt 100 ] || { echo "only $n keypoints"; exit 1; }
# The installed commands run from the prefix.
"$prefix/bin/superncn_colmap_match" --help > /dev/null
"$prefix/bin/superncn_import" --help > /dev/null
python=$(ls -d "$prefix"/lib/python3*/dist-packages 2>/dev/null | head -1 || true)
if [ -n "$python" ]; then
  weights=$(cd "$work" && PYTHONPATH="$python" SUPERNCN_WEIGHTS= /usr/bin/python3 -c \
    "import superncn; print(superncn.__file__); print(superncn.default_weights())")
  echo "$weights"
  grep -q "^$prefix/lib/python3.*/superncn" <<< "$weights" || { echo "python imported another superncn"; exit 1; }
  grep -q "^$prefix/share/superncn/models/superncn_v9_one_pass_v2.pt$" <<< "$weights" ||
    { echo "python found another model"; exit 1; }
fi
echo "install test: passed"

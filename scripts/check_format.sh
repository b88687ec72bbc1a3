#!/usr/bin/env bash
# Every C++ source of the project is as clang-format writes it (.clang-format: Google, 120 columns), so a change keeps
# the style it found. Fix with: clang-format -i FILES. Exit 77 (skipped) without clang-format, except under CI=true.
# Usage: scripts/check_format.sh [SOURCE_DIR]
set -euo pipefail
cd "${1:-$(dirname "$0")/..}"
if ! command -v clang-format > /dev/null; then
  [ "${CI:-}" = true ] && { echo "FAIL: clang-format is missing (scripts/install_deps.sh installs it)"; exit 1; }
  echo "SKIP: no clang-format"
  exit 77
fi
if [ -d .git ]; then
  mapfile -t files < <(git ls-files '*.cc' '*.h')
else
  mapfile -t files < <(find . -path './build*' -prune -o \( -name '*.cc' -o -name '*.h' \) -print)
fi
clang-format --dry-run -Werror "${files[@]}"
echo "${#files[@]} sources as clang-format writes them"

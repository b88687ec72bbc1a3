#!/usr/bin/env bash
# The sanitizer and fuzz build: clang with ASan + UBSan over the torch-free libraries (database, importer, pairs,
# image listing) into build-fuzz/, their unit tests and the committed fuzz corpora replayed under the sanitizers,
# then each libFuzzer target fuzzed for FUZZ_SECONDS (default 20; new inputs go to a scratch folder, not the corpus).
# Usage: scripts/fuzz.sh   (from anywhere; scripts/install_deps.sh installs clang)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=${FUZZ_SECONDS:-20}
build=$root/build-fuzz
CC=clang CXX=clang++ cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSUPERNCN_TORCH_FREE=ON \
  > /dev/null
cmake --build "$build" -j "$(nproc)"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
(cd "$build" && ctest --output-on-failure -j 2)
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
for target in colmap_text_fuzzer lists_fuzzer hloc_h5_fuzzer; do
  mkdir -p "$scratch/$target"
  echo "fuzz.sh: $target for $seconds s"
  if ! "$build/fuzz/$target" -max_total_time="$seconds" -rss_limit_mb=2048 -max_len=4096 -print_final_stats=1 \
    -artifact_prefix="$scratch/$target-" "$scratch/$target" "$root/fuzz/corpus/$target" > "$scratch/$target.log" 2>&1; then
    tail -40 "$scratch/$target.log"
    echo "fuzz.sh: $target found a failing input (above)" >&2
    exit 1
  fi
  grep -E "^(Done|stat::number_of_executed_units|stat::peak_rss_mb)" "$scratch/$target.log" || true
done

#!/usr/bin/env bash
# Builds the fuzz targets (clang, ASan + UBSan + libFuzzer) and runs each for SECONDS
# (default 30) on its generated seed corpus plus every kept regression input. Exit status is
# non-zero if any target finds a crash; the crashing input is left in BUILD/fuzz-artifacts/.
# Every crash becomes a regression test: fix the bug, then copy the input to
# tests/fuzz/regressions/<target>/ under a name that says what it broke (see the README
# there); the <target>_regressions test replays it in every build from then on.
#   bash tests/fuzz/run_fuzzers.sh [SECONDS] [BUILD_DIR]
set -euo pipefail
cd "$(dirname "$0")/../.."
SECONDS_EACH=${1:-30}
BUILD=${2:-build-sanitize}
JOBS=${PROBEFORGE_JOBS:-2}
mkdir -p "$BUILD"
CC=clang-14 CXX=clang++-14 cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DPROBEFORGE_SANITIZE=ON -DPROBEFORGE_FUZZ=ON -DPROBEFORGE_BUILD_BENCHMARKS=OFF > "$BUILD/configure.log"
cmake --build "$BUILD" -j "$JOBS" --target chunk_reader_fuzz manifest_reader_fuzz gltf_import_fuzz settings_fuzz \
  make_fuzz_corpus
corpus="$BUILD/fuzz-corpus"
rm -rf "$corpus"
"$BUILD/tests/fuzz/make_fuzz_corpus" "$corpus"
mkdir -p "$BUILD/fuzz-artifacts"
status=0
for target in chunk_reader_fuzz manifest_reader_fuzz gltf_import_fuzz settings_fuzz; do
  echo "fuzz: $target for ${SECONDS_EACH}s"
  if ! "$BUILD/tests/fuzz/$target" -max_total_time="$SECONDS_EACH" -max_len=262144 -timeout=10 -rss_limit_mb=4096 \
       -artifact_prefix="$BUILD/fuzz-artifacts/$target-" -print_final_stats=1 "$corpus/$target" \
       tests/fuzz/regressions/$target \
       > "$BUILD/fuzz-$target.log" 2>&1; then
    echo "fuzz: $target FAILED (see $BUILD/fuzz-$target.log)"
    tail -40 "$BUILD/fuzz-$target.log"
    status=1
  else
    grep -E "stat::number_of_executed_units|cov:" "$BUILD/fuzz-$target.log" | tail -2
  fi
done
exit $status

#!/usr/bin/env bash
# The two commands of the README, for a fresh Debian 12 machine (run as root, or with sudo):
#   bash run.sh example   install what is missing, build (Release), bake examples/room.json,
#                         validate what was baked
#   bash run.sh test      install what is missing (and Slurm for the farm test), build, run the
#                         whole test suite (ctest), then
#                         again built with ASan + UBSan (clang), then each fuzz target for 10 s
# Both are idempotent: packages already installed and an up-to-date build are skipped.
set -euo pipefail
cd "$(dirname "$0")"

PACKAGES=(cmake ninja-build g++ clang-14 libclang-rt-14-dev pkg-config
          libembree-dev libopenmesh-dev libopenexr-dev libtinygltf-dev libcli11-dev nlohmann-json3-dev
          libtbb-dev libpng-dev libgtest-dev libgmock-dev libbenchmark-dev libosd-dev)
# The test run also starts a single-node Slurm for the farm test (tests/farm/).
TEST_PACKAGES=(slurmctld slurmd slurm-client munge)
BUILD_DIR=${PROBEFORGE_BUILD_DIR:-build}
JOBS=${PROBEFORGE_JOBS:-2}

install_missing() {
  local missing=()
  for p in "${PACKAGES[@]}" "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  [ ${#missing[@]} -eq 0 ] && return 0
  echo "installing: ${missing[*]}"
  local sudo=()
  [ "$(id -u)" -eq 0 ] || sudo=(sudo)
  "${sudo[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

build() {
  cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release
  cmake --build "$BUILD_DIR" -j "$JOBS"
}

case "${1:-}" in
  example)
    install_missing
    build
    "$BUILD_DIR/tools/probeforge" bake examples/room.json -o "$BUILD_DIR/example_bake" \
      --report "$BUILD_DIR/example_report.json"
    "$BUILD_DIR/tools/probeforge" validate "$BUILD_DIR/example_bake"
    echo "report: $BUILD_DIR/example_report.json"
    ;;
  test)
    install_missing "${TEST_PACKAGES[@]}"
    build
    ctest --test-dir "$BUILD_DIR" -j "$JOBS" --output-on-failure --timeout 600
    # ThreadSanitizer on the runtime's threading tests, over the example scene baked by the
    # build above, and on a two-thread bake of it (libbake's loops on std::threads there).
    TSAN_DIR=${BUILD_DIR}-tsan
    TSAN_BAKED=$(realpath -m "$TSAN_DIR-baked")
    "$BUILD_DIR/tools/probeforge" bake -q examples/room.json -o "$TSAN_BAKED"
    CC=clang-14 CXX=clang++-14 cmake -S . -B "$TSAN_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release \
      -DPROBEFORGE_TSAN=ON -DPROBEFORGE_TSAN_BAKED="$TSAN_BAKED"
    cmake --build "$TSAN_DIR" -j "$JOBS"
    ctest --test-dir "$TSAN_DIR" --output-on-failure --timeout 600
    # The same suite under AddressSanitizer + UndefinedBehaviorSanitizer (any report fails a
    # test). The install/consumer chain is left to the plain build: it links the package with
    # the system compiler; so are the slowest numeric checks (the furnace series, the
    # determinism bakes, which TSan's two-thread bake repeats, and the lighting and relighting
    # checks that take 9-20 s each under ASan, the leak wall among them), the kill-at-every-file
    # test (its subject is the file system, not memory), the farm on Slurm, the two
    # incremental-bake tests (ChunkJobs.Parts*, ARebake* and the CLI farm tests run the same
    # code under ASan) and the two sample-while-streaming tests (8-9 s each here; the TSan
    # build runs the same scenarios, tests/tsan): every other test runs their code too.
    SAN_DIR=${BUILD_DIR}-sanitize
    CC=clang-14 CXX=clang++-14 cmake -S . -B "$SAN_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release \
      -DPROBEFORGE_SANITIZE=ON -DPROBEFORGE_FUZZ=ON -DPROBEFORGE_BUILD_BENCHMARKS=OFF
    cmake --build "$SAN_DIR" -j "$JOBS"
    ctest --test-dir "$SAN_DIR" -j "$JOBS" --output-on-failure --timeout 900 -E "install_package|consumer_|FurnaceBounces|ByteIdentical|ABakeKilledAfterAnyFile|slurm_farm|AGiOnlyAreaLight|ALampAroundACorner|IrradianceMapAndDominantLightOnly|ABoxLightOverTheWholeScene|NoSunMeansNoSunRays|BlendingIsLinearInTime|DoublingEveryLightDoubles|ConvergesToAFreshBake|ExrSkyOfOneColour|MovingOneObjectRebakes|ABakeIntoItsOwnFolder|LightDoesNotLeakThroughAFiveCentimetreWall|SamplingWhileAnotherThreadStreams|SamplingFromAnotherThreadWhileRelightingAndStreaming"
    # Fuzz every target for a fixed, short time (run the script with more seconds for more).
    bash tests/fuzz/run_fuzzers.sh "${PROBEFORGE_FUZZ_SECONDS:-10}" "$SAN_DIR"
    ;;
  *)
    echo "usage: bash run.sh example|test" >&2
    exit 2
    ;;
esac

#!/usr/bin/env bash
# AddressSanitizer + UndefinedBehaviorSanitizer (float-cast-overflow included, every report fatal) over the
# test suite: memory errors, leaks, overflows and out-of-range float-to-int conversions on the paths the tests
# take, every bad-input test included. Left out: whole-sequence runs that take minutes each under ASan
# (KeyframeGraph.*, Monocular.*, CliMonocular.*, the CLI's end-to-end scripts); their code is that of the tests kept
# (odometry, tracker, bundle, graph pieces), and the release and TSan runs go through them.
#   bash scripts/asan.sh [BUILD_DIR]   (default build-asan/; needs scripts/setup.sh's packages)
# .ci/lsan.supp lists the leak reports that are libraries' own, not this project's.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-asan}
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCNNSLAM_ASAN=ON -DCNNSLAM_BUILD_BENCH=OFF > /dev/null
cmake --build "$build" -j"$(nproc)" | tail -1
export ASAN_OPTIONS="detect_leaks=1 abort_on_error=0 exitcode=67 detect_stack_use_after_return=0"
export LSAN_OPTIONS="suppressions=$PWD/.ci/lsan.supp print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1 halt_on_error=1 exitcode=68"
ctest --test-dir "$build" --output-on-failure -j"$(nproc)" --timeout 600 \
  -E '^(KeyframeGraph\.|Monocular\.|CliMonocular\.|CliRun\.|CliModels\.|Install\.|Python\.)'
echo "asan: no reports"

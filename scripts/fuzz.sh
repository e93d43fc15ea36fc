#!/usr/bin/env bash
# libFuzzer over the readers (tests/fuzz/: images, depth images, TUM lists, trajectories, camera calibrations,
# model cards, PLY), each for a fixed number of executions from its seed corpus, with ASan + UBSan
# (float-cast-overflow included) in every module. A reader must return its documented value or throw
# cnnslam::Error; a crash, a sanitizer report, another exception, a timeout or an out-of-memory fails the run,
# and the input that did it is kept in BUILD_DIR/fuzz-artifacts/ (add it to tests/fuzz/corpus/<reader>/ once
# mended: the replay tests run it from then on).
#   bash scripts/fuzz.sh [BUILD_DIR] [RUNS]   (default build-fuzz/, 20000 executions a reader; CI)
#   FUZZ_READERS="ply image" bash scripts/fuzz.sh ...   (some readers only)
# bench/fuzz/bench_fuzz.sh runs 10^6 executions a reader. The run is deterministic (-seed=1).
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-fuzz}
runs=${2:-20000}
readers=${FUZZ_READERS:-"image depth tum_list trajectory camera_yaml model_card ply"}
cxx=${FUZZ_CXX:-$(command -v clang++-14 || command -v clang++ || true)}
[ -n "$cxx" ] || { echo "fuzz: no clang++ (Debian: clang-14 libclang-rt-14-dev; scripts/setup.sh installs them)"; exit 1; }
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER="$cxx" -DCNNSLAM_FUZZ=ON > /dev/null
targets=()
for r in $readers; do targets+=("fuzz_$r"); done
cmake --build "$build" -j"$(nproc)" --target "${targets[@]}" | tail -1
work=$(mktemp -d /tmp/cnnslam_fuzz.XXXXXX)
trap 'kill $(jobs -p) 2> /dev/null || true; rm -rf "$work"' EXIT
artifacts="$build/fuzz-artifacts"
mkdir -p "$artifacts"
export ASAN_OPTIONS="detect_leaks=1 detect_stack_use_after_return=0"
export UBSAN_OPTIONS="print_stacktrace=1 halt_on_error=1"
# OpenCV's decoders allocate the whole image first, up to 2^30 pixels unless told less; the readers check PNG
# and JPEG headers against 100 megapixels themselves, this covers the other formats (TIFF) in the fuzz runs.
export OPENCV_IO_MAX_IMAGE_PIXELS=100000000

# One reader: new inputs go to a scratch corpus (the seeds in the tree are only read).
fuzz_one() {
  local r=$1
  mkdir -p "$work/corpus_$r"
  local start end rc=0
  start=$(date +%s.%N)
  "$build/tests/fuzz/fuzz_$r" -runs="$runs" -seed=1 -timeout=20 -rss_limit_mb=2048 -max_len=8192 \
    -print_final_stats=1 -artifact_prefix="$artifacts/${r}_" "$work/corpus_$r" "tests/fuzz/corpus/$r" \
    > "$work/$r.log" 2>&1 || rc=$?
  end=$(date +%s.%N)
  local execs units
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$work/$r.log" | tail -1)
  units=$(find "$work/corpus_$r" -type f | wc -l)
  echo "$r ${execs:-?} $(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.1f", b - a }') $units $rc" > "$work/$r.row"
}

# As many readers at a time as there are cores.
for r in $readers; do
  while (($(jobs -rp | wc -l) >= $(nproc))); do wait -n || true; done
  fuzz_one "$r" &
done
wait
# A target that crashed exits without removing its scratch folder (tests/fuzz/fuzz_input.h): those of
# processes that are gone.
for d in /dev/shm/cnnslam_fuzz_* "${TMPDIR:-/tmp}"/cnnslam_fuzz_[0-9]*; do
  [ -d "$d" ] && ! kill -0 "${d##*_}" 2> /dev/null && rm -rf "$d"
done

printf "%-12s %10s %9s %9s %11s  %s\n" reader executions seconds exec/s new_inputs result
failed=0
for r in $readers; do
  read -r name execs secs units rc < "$work/$r.row"
  rate=$(awk -v e="$execs" -v s="$secs" 'BEGIN { if (e ~ /^[0-9]+$/ && s > 0) printf "%.0f", e / s; else print "?" }')
  result=ok
  if [ "$rc" != 0 ]; then result="FAILED (exit $rc)"; failed=1; fi
  printf "%-12s %10s %9.1f %9s %11s  %s\n" "$name" "$execs" "$secs" "$rate" "$units" "$result"
done
if ((failed)); then
  for r in $readers; do
    read -r _ _ _ _ rc < "$work/$r.row"
    if [ "$rc" != 0 ]; then echo "--- fuzz_$r:"; grep -v '^#\|^INFO\|^\s*$' "$work/$r.log" | tail -40 || true; fi
  done
  echo "fuzz: failures; inputs kept in $artifacts/"
  exit 1
fi
echo "fuzz: no failures"

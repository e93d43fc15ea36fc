#!/usr/bin/env bash
# ThreadSanitizer run of what starts threads of its own: the background-stage worker (util::Worker), the
# asynchronous sink and the key-frame graph built on it, the background key-frame depth (their tests), and one whole `run --async`
# with every thread (network in the background, pose-graph worker, output writers). The slowest tests
# (seconds each, a minute under TSan) are left to the whole run, which goes through the same code.
#   bash scripts/tsan.sh [BUILD_DIR]   (default build-tsan/; needs scripts/setup.sh's packages)
# TBB's and OpenCV's own parallel loops run on the calling thread in this build (cmake/tsan_serial_libraries.cc);
# .ci/tsan.supp lists the library reports that are not this project's.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-tsan}
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCNNSLAM_TSAN=ON -DCNNSLAM_BUILD_BENCH=OFF > /dev/null
cmake --build "$build" -j"$(nproc)" --target test_util test_publish test_system cnnslam_cli | tail -1
# Open3D (the mesh, at the end of a run) parallelises with OpenMP, whose runtime TSan does not see into.
export OMP_NUM_THREADS=1
export TSAN_OPTIONS="halt_on_error=1 exitcode=66 suppressions=$PWD/.ci/tsan.supp"
"$build/tests/publish/test_publish"
"$build/tests/util/test_util" --gtest_filter='Worker.*'
"$build/tests/system/test_system" \
  --gtest_filter='KeyframeGraph.*:KeyframeStore.*:Monocular.DestroyedWithAPredictionRunning-KeyframeGraph.LoopClosureRemovesDrift:KeyframeGraph.FeatureRotationsRemoveMostOfARotationDrift:KeyframeGraph.BundleAdjustmentRemovesMostOfADriftInRotationAndDirectionOfTravel'
work=$(mktemp -d /tmp/cnnslam_tsan.XXXXXX)
trap 'rm -rf "$work"' EXIT
# The sequence is written by the normal build if there is one (GDAL's TIFF writer is slow under TSan).
synth="$build/app/cnnslam"
[ -x build/app/cnnslam ] && synth=build/app/cnnslam
"$synth" synth --frames 90 --width 320 --height 240 --seed 3 --out "$work/syn" > /dev/null
# With the live model: fused on the model's thread, read on the frame thread.
printf 'global_model:\n  live: true\n' > "$work/live.yaml"
"$build/app/cnnslam" run --no-progress --async --depth-source simulated --dataset "$work/syn" --out "$work/out" \
  --config "$work/live.yaml" > "$work/log" 2>&1 || { cat "$work/log"; echo "tsan: the pipeline run failed"; exit 1; }
# The simulated network is fast, so it runs in the frame loop; the real one runs on its own thread.
shared=${CNNSLAM_SHARED_DIR:-../shared}
if [ -f "$shared/models/pydnet-matterport/pydnet_matterport_640x448.onnx" ] && [ -d "$shared/data/7scenes-redkitchen-a" ]; then
  "$build/app/cnnslam" run --no-progress --async --depth-source cnn --max-frames 45 \
    --dataset "$shared/data/7scenes-redkitchen-a" --out "$work/out_cnn" > "$work/log" 2>&1 \
    || { cat "$work/log"; echo "tsan: the pipeline run with the network failed"; exit 1; }
else
  echo "tsan: ../shared has no PyDNet or 7-Scenes: the run with the network in the background is skipped"
fi
echo "tsan: no reports"

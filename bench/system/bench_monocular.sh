#!/usr/bin/env bash
# bench_monocular: the monocular pipeline (issue 5's figures) end to end through `cnnslam run`, as a table.
#   bash bench/system/bench_monocular.sh [BUILD_DIR]   (default build/)
# 1. 7-Scenes redkitchen frames 0-599 with PyDNet: the full system and each ablation (--no-bundle: the pose
#    graph without the key-frame bundle adjustment (and so without depth correction); --no-depth-correction:
#    key-frame depth as refined; --no-loops: the pose graph without loop closure; --no-graph: the odometry alone; --no-refine, --no-propagation,
#    --no-uncertainty), and the network in the frame loop (--sequential; the default runs it in the background): ATE (none / SE3 / Sim3, metres; the unaligned figure uses the card's
#    nominal scale at the first key-frame and the first ground-truth pose), key-frame depth within 10% of the
#    Kinect (network, refined and final (corrected by the bundle adjustment's points), at the run's Sim(3) scale and at each key-frame's median scale), fps, lost frames.
# 2. Rendered sequences (seeds 3, 8, 11; textured, texture-less and pure rotation) with the simulated network:
#    the same figures, where the truth is exact.
# Numbers depend on the machine's load; each row is one run.
set -euo pipefail
build=${1:-build}
cli="$build/app/cnnslam"
shared=${CNNSLAM_SHARED_DIR:-$(dirname "$0")/../../../shared}
work=$(mktemp -d /tmp/cnnslam_bench_mono.XXXXXX)
trap 'rm -rf "$work"' EXIT
[ -x "$cli" ] || { echo "bench_monocular: $cli not found (build first)"; exit 1; }

row() {  # label, run folder
  python3 - "$1" "$2" <<'PY'
import json, sys
label, out = sys.argv[1], sys.argv[2]
run = json.load(open(out + "/run.json"))
ev = json.load(open(out + "/eval.json"))
ate = {k: ev["ate"][k]["error_m"]["rmse"] for k in ("none", "se3", "sim3")}
kd = ev.get("keyframe_depth", {})
def share(which, scale):
    try: return 100 * kd[which][scale]["frame_mean"]["correct_share"]
    except KeyError: return float("nan")
odo = ev.get("ate_odometry", {}).get("sim3", {}).get("error_m", {}).get("rmse", float("nan"))
pg = run.get("pose_graph", {})
print(f"{label:<34} {ate['none']:7.3f} {ate['se3']:7.3f} {ate['sim3']:7.3f} {odo:7.3f} {pg.get('loop_edges', 0):3d}  "
      f"{share('network','run_scale'):5.1f} {share('final','run_scale'):5.1f}  "
      f"{share('network','keyframe_median_scale'):5.1f} {share('refined','keyframe_median_scale'):5.1f} {share('final','keyframe_median_scale'):5.1f}  "
      f"{run['timing']['fps']:6.1f} {run['counts']['keyframes']:4d} {run['counts']['lost_frames']:4d} "
      f"{run['timing'].get('peak_memory_mib', 0):6.0f}  cnn+kf {run['timing']['stages']['keyframe']['total_s']:5.1f}s "
      f"refine {run['timing']['stages']['refine']['total_s']:4.1f}s align {run['timing']['stages']['align']['total_s']:4.1f}s")
PY
}
header() {
  echo "run                                ATE m: none     se3    sim3 (odometry) loops | depth within 10% (%): run scale  kf median | fps   kf  lost  MiB   time per stage"
  echo "                                                                                 network final  network refined final"
}

seq="$shared/data/7scenes-redkitchen-a"
if [ -d "$seq" ] && [ -f "$shared/models/pydnet-matterport/pydnet_matterport_640x448.onnx" ]; then
  echo "== 7-Scenes redkitchen frames 0-599, monocular, PyDNet (2 CPU threads for the network)"
  header
  for flags in "" "--sequential" "--no-bundle" "--no-depth-correction" "--no-loops" "--no-graph" "--no-refine" "--no-propagation" "--no-uncertainty"; do
    "$cli" run --no-progress --depth-source cnn --anchor-to-gt --dataset "$seq" --out "$work/7s" --overwrite $flags > "$work/log" 2>&1 \
      || { tail -3 "$work/log"; exit 1; }
    row "pydnet ${flags:-(full system)}" "$work/7s"
  done
else
  echo "== 7-Scenes / PyDNet not found under $shared: skipped"
fi

echo
echo "== rendered sequences (320x240, 150 frames), monocular, simulated network (realistic errors)"
header
for spec in "3 1 handheld" "8 1 handheld" "11 1 handheld" "3 0 handheld" "5 1 rotation" "8 1 mixed"; do
  set -- $spec
  "$cli" synth --frames 150 --width 320 --height 240 --seed "$1" --textured "$2" --motion "$3" --out "$work/syn" > /dev/null
  for flags in "" "--no-refine"; do
    "$cli" run --no-progress --depth-source simulated --anchor-to-gt --dataset "$work/syn" --out "$work/rs" --overwrite $flags \
      > "$work/log" 2>&1 || { tail -3 "$work/log"; exit 1; }
    label="seed $1 $3"; [ "$2" = 0 ] && label="$label texture-less"
    row "$label ${flags}" "$work/rs"
  done
  rm -rf "$work/syn"
done

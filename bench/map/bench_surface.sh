#!/usr/bin/env bash
# bench_surface: how close the global model (map.ply) lies to the true surface (issue 17, item 5), as a markdown
# table: `cnnslam run` on 7-Scenes redkitchen frames 0-599 in the default (monocular, PyDNet) mode and in RGB-D
# mode (--depth-source sensor), then `cnnslam eval surface` on each run.
#   bash bench/map/bench_surface.sh [BUILD_DIR]   (default build/)
#   RUN_FLAGS="..."  extra flags for both runs (default: --sequential, identical results run to run)
#   OUT=DIR          keep the runs and the JSON there (default: a temporary folder, removed at the end)
# The reference: the Kinect depth of every 5th frame, placed with the ground-truth poses, 2 cm voxels, depth up to
# 4 m; the model is brought into the ground-truth frame by the Sim(3) alignment of trajectory.txt (Umeyama). For
# the RGB-D run a second row uses SE(3) (the map is metric: the Sim(3) fit's scale of ~1.02 shifts far points).
# Each mode runs with both fusions of the global model (voxels, the default; surfels), and each model is
# evaluated as written and voxel-downsampled to 2 cm (so that models of other densities compare by the surface
# they cover), and so is its mesh (map_mesh.ply's vertices).
# Distances are searched up to 2 m: a "max" of ">= 2.00" means some points have no reference point within 2 m.
# Numbers depend on the machine's load (time columns); each row is one run.
set -euo pipefail
build=${1:-build}
cli="$build/app/cnnslam"
shared=${CNNSLAM_SHARED_DIR:-$(dirname "$0")/../../../shared}
seq="$shared/data/7scenes-redkitchen-a"
run_flags=${RUN_FLAGS:---sequential}
[ -x "$cli" ] || { echo "bench_surface: $cli not found (build first)"; exit 1; }
if [ ! -d "$seq" ]; then
  echo "bench_surface: $seq not found (the 7-Scenes frames live in ../shared beside the repository): skipped"
  exit 0
fi
if [ -n "${OUT:-}" ]; then
  work=$OUT
  mkdir -p "$work"
else
  work=$(mktemp -d /tmp/cnnslam_bench_surface.XXXXXX)
  trap 'rm -rf "$work"' EXIT
fi

row() {  # label, run folder, surface JSON, seconds eval surface took
  python3 - "$@" <<'PY'
import json, sys
label, out, surface, eval_s = sys.argv[1], sys.argv[2], sys.argv[3], float(sys.argv[4])
run = json.load(open(out + "/run.json"))
s = json.load(open(surface))
m, a = s["model"], s["alignment"]
cap = m["search_cap_m"]
def dist(d): return (">= " if d >= cap else "") + f"{d:.3f}"
within = " | ".join(f"{100 * w['share']:.1f}" for w in m["within"])
fusion = run.get("global_model", {}).get("fusion", {}).get("seconds")
fusion = f"{fusion:.2f}" if fusion is not None else "n/a"
print(f"| {label} | {run['counts']['keyframes']} | {m['points']} | {m['reference_points']} | {a['alignment']} {a['scale']:.3f} "
      f"| {a['ate_rmse_m']:.3f} | {within} | {dist(m['median_m'])} | {dist(m['p90_m'])} | {dist(m['max_m'])} "
      f"| {100 * m['far_share']:.2f} | {100 * m['completeness_share']:.1f} | {fusion} | {eval_s:.2f} |")
PY
}

evaluate() {  # label, run folder, JSON name, extra eval flags
  local label=$1 out=$2 json=$2/$3
  shift 3
  local t0=$EPOCHREALTIME
  "$cli" eval surface --dataset "$seq" --run "$out" --json "$json" "$@" > "${json%.json}.log" 2>&1 \
    || { tail -3 "${json%.json}.log"; exit 1; }
  local t1=$EPOCHREALTIME
  row "$label" "$out" "$json" "$(python3 -c "print($t1 - $t0)")"
}

echo "== 7-Scenes redkitchen frames 0-599: global model against the Kinect surface (every 5th frame, 2 cm voxels)"
echo "run flags: $run_flags"
echo
echo "| mode | key-frames | model points | reference points | alignment, scale | ATE m | within 2 cm % | 5 cm % | 10 cm % | median m | p90 m | max m | > 1 m % | completeness 5 cm % | fusion s | eval s |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
printf 'global_model:\n  fusion: surfels\n' > "$work/surfels.yaml"
for mode in monocular rgbd; do
  for fusion in voxels surfels; do
    flags=""
    [ "$mode" = rgbd ] && flags="--depth-source sensor"
    [ "$fusion" = surfels ] && flags="$flags --config $work/surfels.yaml"
    out="$work/$mode-$fusion"
    # shellcheck disable=SC2086  # flags are words
    "$cli" run --no-progress $run_flags $flags --dataset "$seq" --out "$out" --overwrite > "$out.log" 2>&1 \
      || { tail -3 "$out.log"; exit 1; }
    depth=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['depth_source'])" "$out/run.json")
    align=sim3
    [ "$mode" = rgbd ] && align=se3  # a metric map: its rigid alignment
    evaluate "$mode ($depth), $fusion, $align" "$out" surface.json --align $align
    evaluate "$mode ($depth), $fusion, $align, 2 cm voxels" "$out" surface_2cm.json --align $align --model-voxel 0.02
    [ "$fusion" = voxels ] && evaluate "$mode ($depth), mesh vertices, $align, 2 cm voxels" "$out" mesh_2cm.json \
      --align $align --model-voxel 0.02 --model "$out/map_mesh.ply"
  done
done

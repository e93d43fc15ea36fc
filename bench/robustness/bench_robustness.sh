#!/usr/bin/env bash
# bench_robustness: how the monocular system holds on data it was not tuned on (issue 15), as one table.
#   bash bench/robustness/bench_robustness.sh [BUILD_DIR]        (default build/)
#   MODES="default" ONLY="stride" bash bench/robustness/bench_robustness.sh   (a subset: modes, rows matching)
#   REAL_FLAGS="--model models/pydnet-matterport.yaml" bash ...   (more `run` options for the real variants)
#   RUN_FLAGS="--config my.yaml" bash ...                          (more `run` options for every row)
#   DEPTH_SOURCE=sensor bash ...      (every row with that depth source: the RGB-D mode on the same variants)
#   MORE_RENDERS=1 bash ...           (also renders of seeds 6-12, hand-held, summarised apart as "unseen":
#                                      scenes none of the defaults were judged on; and seed 2 run with a focal
#                                      length 10% short and long, summarised as "miscalibrated")
#   MORE_REAL=1 bash ...              (also the 7-Scenes frames as other cameras would give them, summarised apart
#                                      as "unseen-real": mirrored left to right, a room none of the defaults were
#                                      judged on; and a 512x384 crop with its principal point off-centre, a
#                                      narrower camera)
# Variants of the 7-Scenes frames in ../shared (bench/robustness/make_variant, renumbered from 0): strides 1-3;
# 200-frame excerpts from offsets 0-400; the first frame duplicated; 10% of frames dropped (seed 1); reversed;
# gain x1.5 from mid-sequence; and, summarised apart as "harder", stride 4, the lens covered for 1 s (30
# frames from frame 200) and a dark block crossing the view (a person walking past, frames 100-179). With
# PyDNet. Then rendered sequences (320x240, 200 frames, simulated network):
# 5 hand-held seeds, fast motion (3x the speed), pure rotation, texture-poor (20% of surfaces textured).
# Each in the default mode (network in the background) and --sequential. Per row: frames tracked, lost,
# relocalised, re-initialised; ATE Sim(3) of the final and the odometry trajectory; final and network key-frame
# depth within 10% (key-frame median scale); fps. Then per mode the mean and the worst of each column.
# Numbers depend on the machine's load (fps, and the default mode's results through timing); each row is one run.
set -euo pipefail
build=${1:-build}
cli="$build/app/cnnslam"
maker="$build/bench/robustness/make_variant"
shared=${CNNSLAM_SHARED_DIR:-$(dirname "$0")/../../../shared}
modes=${MODES:-default sequential}
only=${ONLY:-}
work=$(mktemp -d /tmp/cnnslam_bench_robust.XXXXXX)
trap 'rm -rf "$work"' EXIT
for f in "$cli" "$maker"; do [ -x "$f" ] || { echo "bench_robustness: $f not found (build first)"; exit 1; }; done
table="$work/table.tsv"
: > "$table"

row() {  # mode, label, kind (real|harder|unseen-real|rendered|unseen|miscalibrated), run folder: one TSV line
  python3 - "$@" >> "$table" <<'PY'
import json, math, sys
mode, label, kind, out = sys.argv[1:5]
nan = float("nan")
try: run = json.load(open(out + "/run.json"))
except Exception: run = {}
try: ev = json.load(open(out + "/eval.json"))
except Exception: ev = {}
c = run.get("counts", {})
frames = c.get("frames", 0)
lost = c.get("lost_frames", frames)
def ate(key):
    try: return ev[key]["sim3"]["error_m"]["rmse"]
    except (KeyError, TypeError): return nan
def depth(which):
    try: return 100 * ev["keyframe_depth"][which]["keyframe_median_scale"]["frame_mean"]["correct_share"]
    except (KeyError, TypeError): return nan
final = ate("ate")
odo = ate("ate_odometry")
if math.isnan(odo): odo = final  # no graph: the odometry is the final trajectory
tracked = 100.0 * (frames - lost) / frames if frames else 0.0
print("\t".join(str(v) for v in [mode, kind, label, frames, f"{tracked:.1f}", lost, c.get("relocalisations", 0),
      c.get("reinitialisations", 0), f"{final:.4f}", f"{odo:.4f}", f"{depth('final'):.1f}", f"{depth('network'):.1f}",
      f"{run.get('timing', {}).get('fps', 0):.1f}", run.get("ended", "no run.json")]))
PY
}

run_one() {  # mode, label, kind, dataset, depth source, more run options
  local mode=$1 label=$2 kind=$3 data=$4 source=$5 flags="${RUN_FLAGS:-} ${6:-}"
  [ "$mode" = sequential ] && flags="$flags --sequential"
  rm -rf "$work/out"
  "$cli" run --no-progress --depth-source "$source" --anchor-to-gt --dataset "$data" --out "$work/out" $flags \
    > "$work/log" 2>&1 || echo "($label, $mode: exit $?; $(tail -1 "$work/log"))" >&2
  row "$mode" "$label" "$kind" "$work/out"
}

wanted() { [ -z "$only" ] || [[ "$1" == *"$only"* ]]; }

seq="$shared/data/7scenes-redkitchen-a"
real=(
  "stride 1|--stride 1"
  "stride 2|--stride 2"
  "stride 3|--stride 3"
  "offset 0 (200 frames)|--offset 0 --count 200"
  "offset 100 (200 frames)|--offset 100 --count 200"
  "offset 200 (200 frames)|--offset 200 --count 200"
  "offset 300 (200 frames)|--offset 300 --count 200"
  "offset 400 (200 frames)|--offset 400 --count 200"
  "first frame duplicated|--duplicate-first"
  "10% dropped (seed 1)|--drop 0.1 --seed 1"
  "reversed|--reverse"
  "gain x1.5 from mid|--gain-from-mid 1.5"
)
# Harder than the issue's variants, summarised on their own so that the issue's means stay comparable:
# stride 4 (a camera four times as fast) and the lens covered for a second, which lose frames and make the
# system re-initialise, which none of the variants above does; and a moving object crossing the view.
harder=(
  "stride 4|--stride 4"
  "covered 1 s from frame 200|--cover 200 30"
  "occluder crossing (frames 100-179)|--occlude 100 80"
)
# MORE_REAL: the same frames as other cameras would have given them (make_variant writes their intrinsics).
unseen_real=(
  "mirrored|--mirror"
  "crop 512x384 off-centre|--crop 84 58 512 384"
)
if [ -d "$seq" ] && [ -f "$shared/models/pydnet-matterport/pydnet_matterport_640x448.onnx" ]; then
  kinds="real harder"
  [ -n "${MORE_REAL:-}" ] && kinds="$kinds unseen-real"
  for kind in $kinds; do
    case $kind in
      real) specs=("${real[@]}") ;;
      harder) specs=("${harder[@]}") ;;
      *) specs=("${unseen_real[@]}") ;;
    esac
    for spec in "${specs[@]}"; do
      label=${spec%%|*}; args=${spec#*|}
      wanted "$label" || continue
      rm -rf "$work/var"
      "$maker" "$seq" "$work/var" $args > /dev/null
      for mode in $modes; do run_one "$mode" "$label" "$kind" "$work/var" "${DEPTH_SOURCE:-cnn}" "${REAL_FLAGS:-}"; done
    done
  done
else
  echo "== 7-Scenes / PyDNet not found under $shared: real variants skipped" >&2
fi

rendered=(
  "render seed 1 handheld|--seed 1"
  "render seed 2 handheld|--seed 2"
  "render seed 3 handheld|--seed 3"
  "render seed 4 handheld|--seed 4"
  "render seed 5 handheld|--seed 5"
  "render seed 3 fast (3x speed)|--seed 3 --speed 0.75"
  "render seed 5 pure rotation|--seed 5 --motion rotation"
  "render seed 3 texture-poor|--seed 3 --textured 0.2"
)
render_rows() {  # kind, specs ("label|synth args", or "label|synth args|focal factor" for a wrong calibration)
  local kind=$1 spec label args focal flags; shift
  for spec in "$@"; do
    label=${spec%%|*}; args=${spec#*|}; focal=1; flags=""
    if [[ "$args" == *"|"* ]]; then focal=${args#*|}; args=${args%%|*}; fi
    wanted "$label" || continue
    rm -rf "$work/syn"
    "$cli" synth --quiet --frames 200 --width 320 --height 240 $args --out "$work/syn" > /dev/null
    if [ "$focal" != 1 ]; then  # the camera file a user with a miscalibrated camera would give
      if ! awk -v k="$focal" '$1 == "fx:" || $1 == "fy:" { $2 = $2 * k; n++ } { print } END { exit (n != 2) }' \
        "$work/syn/camera.yaml" > "$work/calib.yaml"; then
        echo "bench_robustness: no fx and fy lines in the render's camera.yaml" >&2; exit 1
      fi
      flags="--calib $work/calib.yaml"
    fi
    for mode in $modes; do run_one "$mode" "$label" "$kind" "$work/syn" "${DEPTH_SOURCE:-simulated}" "$flags"; done
  done
}
render_rows rendered "${rendered[@]}"
if [ -n "${MORE_RENDERS:-}" ]; then
  unseen=()
  for seed in 6 7 8 9 10 11 12; do unseen+=("render seed $seed handheld|--seed $seed"); done
  # A calibration 10% off (the focal length given to `run`; the render's is exact). The real 7-Scenes
  # odometry turns 12% less than its ground truth; with a focal length 10% too long a render's turns 5-8% less.
  render_rows unseen "${unseen[@]}"
  render_rows miscalibrated "render seed 2, focal 10% short|--seed 2|0.9" "render seed 2, focal 10% long|--seed 2|1.1"
fi

python3 - "$table" <<'PY'
import math, sys
rows = [l.rstrip("\n").split("\t") for l in open(sys.argv[1]) if l.strip()]
cols = ["frames", "tracked %", "lost", "reloc", "reinit", "ATE final", "ATE odom", "depth final", "depth net", "fps"]
# For the summary: which direction is worse per column.
worse_is_low = {"tracked %": True, "depth final": True, "depth net": True, "fps": True}
def num(v):
    try: return float(v)
    except ValueError: return float("nan")
hdr = f"{'mode':<10} {'variant':<30} " + " ".join(f"{c:>11}" for c in cols) + "  ended"
print(hdr)
print("-" * len(hdr))
for mode in dict.fromkeys(r[0] for r in rows):
    for kind in ("real", "harder", "unseen-real", "rendered", "unseen", "miscalibrated"):
        sel = [r for r in rows if r[0] == mode and r[1] == kind]
        if not sel: continue
        for r in sel:
            print(f"{r[0]:<10} {r[2]:<30} " + " ".join(f"{v:>11}" for v in r[3:13]) + f"  {r[13]}")
        for what in ("mean", "worst"):
            vals = []
            for i, c in enumerate(cols):
                xs = [num(r[3 + i]) for r in sel]
                xs = [x if not math.isnan(x) else (0.0 if worse_is_low.get(c) else float("inf")) for x in xs] \
                    if c.startswith("ATE") or c == "tracked %" else [x for x in xs if not math.isnan(x)]
                if not xs: vals.append("nan"); continue
                if what == "mean": v = sum(xs) / len(xs)
                else: v = min(xs) if worse_is_low.get(c) else max(xs)
                vals.append(f"{v:.4f}" if c.startswith("ATE") else f"{v:.1f}")
            print(f"{mode:<10} {'** ' + kind + ' ' + what:<30} " + " ".join(f"{v:>11}" for v in vals))
        print()
PY

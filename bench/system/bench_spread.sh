#!/usr/bin/env bash
# bench_spread: how much one 7-Scenes figure can be trusted. ATE (Sim(3)) of the full system on 7-Scenes
# redkitchen frames 0-599 with PyDNet, over five key-frame spacings (--kf-translation 0.08..0.12, the
# default 0.10 in the middle), with the network in the frame loop (--sequential) and in the background (the
# default): a change smaller than the spread of a row is noise, not an improvement.
#   bash bench/system/bench_spread.sh [BUILD_DIR] [extra run flags...]   (default build/)
set -euo pipefail
build=${1:-build}
shift || true
cli="$build/app/cnnslam"
shared=${CNNSLAM_SHARED_DIR:-$(dirname "$0")/../../../shared}
seq="$shared/data/7scenes-redkitchen-a"
[ -x "$cli" ] || { echo "bench_spread: $cli not found (build first)"; exit 1; }
if [ ! -d "$seq" ] || [ ! -f "$shared/models/pydnet-matterport/pydnet_matterport_640x448.onnx" ]; then
  echo "bench_spread: 7-Scenes / PyDNet not found under $shared: skipped"; exit 0
fi
work=$(mktemp -d /tmp/cnnslam_bench_spread.XXXXXX)
trap 'rm -rf "$work"' EXIT
echo "ATE Sim(3) m (odometry alone in brackets), 7-Scenes redkitchen 0-599, PyDNet; flags: ${*:-none}"
printf "%-12s" "mode"; for t in 0.08 0.09 0.10 0.11 0.12; do printf "  kf %-13s" "$t"; done; echo "  mean   max"
for mode in --sequential ""; do
  printf "%-12s" "${mode:-background}"
  all=""
  for t in 0.08 0.09 0.10 0.11 0.12; do
    "$cli" run --no-progress --depth-source cnn --anchor-to-gt --kf-translation "$t" --dataset "$seq" \
      --out "$work/r" --overwrite $mode "$@" > "$work/log" 2>&1 || { tail -3 "$work/log"; exit 1; }
    read -r a o < <(python3 -c "
import json; e = json.load(open('$work/r/eval.json'))
print('%.3f %.3f' % (e['ate']['sim3']['error_m']['rmse'], e.get('ate_odometry', e['ate'])['sim3']['error_m']['rmse']))")
    printf "  %.3f (%.3f)    " "$a" "$o"
    all="$all $a"
  done
  echo "$all" | tr ' ' '\n' | awk 'NF {s += $1; if ($1 > m) m = $1; n++} END {printf "  %.3f  %.3f\n", s / n, m}'
done

#!/usr/bin/env bash
# bench_soak: memory of a long run. Renders a FRAMES-frame sequence (default 30000 at 320x240, the equivalent of
# over 15 minutes of camera), runs it in each depth mode and samples the process's resident memory every
# second against the frames tracked so far (the trajectory is written as the run goes). Prints a table of
# RSS (MiB) by frame, the peak (VmHWM), and the growth per 1000 frames over the last third of the run.
#   bash bench/system/bench_soak.sh [BUILD_DIR]   (default build/)
#   FRAMES=3000 MODES="sensor simulated" SEED=1 bash bench/system/bench_soak.sh
# The rendered sequence takes FRAMES x ~110 kB of disk under $TMPDIR (3.3 GB for 30000 frames).
set -euo pipefail
build=${1:-build}
cli="$build/app/cnnslam"
frames=${FRAMES:-30000}
modes=${MODES:-"sensor simulated"}
seed=${SEED:-1}
[ -x "$cli" ] || { echo "bench_soak: $cli not found (build first)"; exit 1; }
work=$(mktemp -d "${TMPDIR:-/tmp}/cnnslam_bench_soak.XXXXXX")
trap 'rm -rf "$work"' EXIT

"$cli" synth --quiet --frames "$frames" --width 320 --height 240 --seed "$seed" --out "$work/seq" > "$work/synth.log" 2>&1 ||
  { tail -3 "$work/synth.log"; exit 1; }
rows=10
echo "Resident memory (MiB) of 'cnnslam run' against frames tracked; rendered sequence, seed $seed, $frames frames, 320x240"
for mode in $modes; do
  out="$work/out_$mode"
  "$cli" run --no-progress --depth-source "$mode" --dataset "$work/seq" --out "$out" > "$work/run_$mode.log" 2>&1 &
  pid=$!
  : > "$work/samples_$mode"
  while kill -0 "$pid" 2> /dev/null; do
    rss=$(awk '/^VmRSS:/ { print int($2 / 1024) }' "/proc/$pid/status" 2> /dev/null || true)
    hwm=$(awk '/^VmHWM:/ { print int($2 / 1024) }' "/proc/$pid/status" 2> /dev/null || true)
    n=$(grep -vc '^#' "$out/trajectory.txt" 2> /dev/null || true)
    [ -n "$rss" ] && echo "${n:-0} $rss $hwm" >> "$work/samples_$mode"
    sleep 1
  done
  rc=0
  wait "$pid" || rc=$?
  if [ "$rc" != 0 ]; then
    echo "$mode: the run failed (exit $rc)"; tail -3 "$work/run_$mode.log"; continue
  fi
  kf=$(python3 -c "import json; print(json.load(open('$out/run.json'))['counts']['keyframes'])" 2> /dev/null || echo "?")
  awk -v mode="$mode" -v frames="$frames" -v rows="$rows" -v kf="$kf" '
    { f[NR] = $1; r[NR] = $2; if ($3 > peak) peak = $3 }
    END {
      printf "%-10s", mode
      for (i = 1; i <= rows; ++i) {
        target = frames * i / rows; best = 0
        for (j = 1; j <= NR; ++j) if (f[j] <= target) best = j
        printf " %7s", best ? r[best] : "-"
      }
      # Growth over the last third: least squares of RSS against frames.
      n = 0; sx = sy = sxx = sxy = 0
      for (j = 1; j <= NR; ++j) if (f[j] >= frames * 2 / 3 && f[j] < frames) { n++; sx += f[j]; sy += r[j]; sxx += f[j] * f[j]; sxy += f[j] * r[j] }
      slope = (n > 2 && n * sxx - sx * sx > 0) ? (n * sxy - sx * sy) / (n * sxx - sx * sx) * 1000 : 0
      printf "   peak %6d   %+6.1f MiB/1000 frames   (%s key-frames)\n", peak, slope, kf
    }' "$work/samples_$mode" > "$work/row_$mode"
  rows_header=""
  for i in $(seq 1 $rows); do rows_header="$rows_header $(printf '%7d' $((frames * i / rows)))"; done
  [ -f "$work/header_done" ] || { printf "%-10s%s\n" "frames" "$rows_header"; touch "$work/header_done"; }
  cat "$work/row_$mode"
done

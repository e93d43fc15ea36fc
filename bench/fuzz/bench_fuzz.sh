#!/usr/bin/env bash
# The long fuzz run: 10^6 executions of every reader's fuzz target (tests/fuzz/), a table of executions,
# time, rate, new inputs found and the result. CI runs the same targets for 20000 executions each.
#   bash bench/fuzz/bench_fuzz.sh [RUNS]   (default 1000000; about an hour on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/../.."
exec bash scripts/fuzz.sh build-fuzz "${1:-1000000}"

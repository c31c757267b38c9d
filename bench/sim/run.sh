#!/usr/bin/env bash
# Builds and runs the simulator benchmark on 2 threads (the target machine size) and writes
# bench/sim/results.json. Usage: bench/sim/run.sh [BUILD_DIR] [extra r2s2_bench_sim arguments]
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
build="${1:-$root/build}"
shift || true
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" --target r2s2_bench_sim -j2 >/dev/null
"$build/bench/sim/r2s2_bench_sim" --threads 2 --frames 20 --json "$root/bench/sim/results.json" "$@"

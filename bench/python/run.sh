#!/usr/bin/env bash
# bench/python: the per-frame core chain called from Python (the r2s2 module) against the same chain called
# from C++ (bench/core's bench_core, same cube, same threads, run in this script) and against NumPy
# (bench/core/numpy_chain.py). Target: binding overhead <= 10 % over C++ per frame.
# These machines are noisy, so C++ and Python alternate for ROUNDS rounds and the overhead is the median of
# the per-round ratios (with its range).
# Usage: bash bench/python/run.sh [BUILD_DIR] [THREADS] [ROUNDS]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd); root=$(cd "$here/../.." && pwd)
build=${1:-$root/build}; threads=${2:-$(nproc)}; rounds=${3:-5}
out=$(mktemp -d); trap 'rm -rf "$out"' EXIT
py=/usr/bin/python3
export PYTHONPATH="$build/python${PYTHONPATH:+:$PYTHONPATH}"
radar=paper-16ch
: > "$out/rounds.jsonl"
for ((i = 0; i < rounds; ++i)); do
  cpp=$("$build/bench/core/bench_core" "$root/configs/radars/$radar.json" "$out/$radar" "$threads" 1)
  pyb=$("$py" "$here/bench_chain.py" --radar "$root/configs/radars/$radar.json" --cube "$out/$radar/cube.npy" --threads "$threads" --seconds 1)
  echo "{\"cpp\": $cpp, \"py\": $pyb}" >> "$out/rounds.jsonl"
done
np=$("$py" "$root/bench/core/numpy_chain.py" --meta "$out/$radar/meta.json" --cube "$out/$radar/cube.npy" --rd "$out/$radar/rd.npy" --seconds 3)
"$py" - "$out/rounds.jsonl" "$np" <<'PY'
import json, statistics, sys
rounds = [json.loads(l) for l in open(sys.argv[1])]
n = json.loads(sys.argv[2])
cpp_ms = [1e3 / r["cpp"]["chain_fps"] for r in rounds]
py_ms = [1e3 / r["py"]["python_fps"] for r in rounds]
file_ms = [1e3 / r["py"]["python_fps_file_dtype"] for r in rounds]
over = sorted(p / c - 1 for p, c in zip(py_ms, cpp_ms))
file_over = sorted(f / c - 1 for f, c in zip(file_ms, cpp_ms))
med, np_ms = statistics.median(over), 1e3 / n["numpy_fps"]
c, p = statistics.median(cpp_ms), statistics.median(py_ms)
print(f"{rounds[0]['cpp']['radar']}: C++ {c:.3f} ms/frame | Python bindings {p:.3f} ms/frame | NumPy {np_ms:.3f} ms/frame "
      f"({rounds[0]['cpp']['threads']} threads, median of {len(rounds)} alternating rounds) | binding overhead "
      f"{100 * med:+.1f} % (rounds {100 * over[0]:+.1f} .. {100 * over[-1]:+.1f} %; target <= 10 %): "
      f"{'met' if med <= 0.10 else 'NOT met'} | bindings vs NumPy {np_ms / p:.1f}x faster")
print(f"  input as the C++ chain holds it (complex64). From the file's {rounds[0]['py']['cube_dtype']} cube, widened "
      f"to complex64 on every call: {100 * statistics.median(file_over):+.1f} % over C++ "
      f"(rounds {100 * file_over[0]:+.1f} .. {100 * file_over[-1]:+.1f} %)")
PY

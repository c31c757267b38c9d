#!/usr/bin/env bash
# bench/python: the per-frame core chain called from Python (the r2s2 module) against the same chain called
# from C++ (bench/core's bench_core, same cube, same threads, run in this script) and against NumPy
# (bench/core/numpy_chain.py). Target: binding overhead <= 10 % over C++ per frame.
# Usage: bash bench/python/run.sh [BUILD_DIR] [THREADS]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd); root=$(cd "$here/../.." && pwd)
build=${1:-$root/build}; threads=${2:-$(nproc)}
out=$(mktemp -d); trap 'rm -rf "$out"' EXIT
py=/usr/bin/python3
export PYTHONPATH="$build/python${PYTHONPATH:+:$PYTHONPATH}"
radar=paper-16ch
cpp=$("$build/bench/core/bench_core" "$root/configs/radars/$radar.json" "$out/$radar" "$threads" 3)
pyb=$("$py" "$here/bench_chain.py" --radar "$root/configs/radars/$radar.json" --cube "$out/$radar/cube.npy" --threads "$threads" --seconds 3)
np=$("$py" "$root/bench/core/numpy_chain.py" --meta "$out/$radar/meta.json" --cube "$out/$radar/cube.npy" --rd "$out/$radar/rd.npy" --seconds 3)
"$py" - "$cpp" "$pyb" "$np" <<'PY'
import json, sys
c, p, n = (json.loads(a) for a in sys.argv[1:])
cpp_ms, py_ms, np_ms = 1e3 / c["chain_fps"], 1e3 / p["python_fps"], 1e3 / n["numpy_fps"]
file_ms = 1e3 / p["python_fps_file_dtype"]
over = py_ms / cpp_ms - 1
print(f"{c['radar']}: C++ {cpp_ms:.3f} ms/frame | Python bindings {py_ms:.3f} ms/frame | NumPy {np_ms:.3f} ms/frame "
      f"({c['threads']} threads) | binding overhead {100 * over:+.1f} % (target <= 10 %): "
      f"{'met' if over <= 0.10 else 'NOT met'} | bindings vs NumPy {np_ms / py_ms:.1f}x faster")
print(f"  input as the C++ chain holds it (complex64); from the file's {p['cube_dtype']} cube the bindings take "
      f"{file_ms:.3f} ms/frame ({100 * (file_ms / cpp_ms - 1):+.1f} % over C++: one widening copy per frame)")
PY

#!/usr/bin/env bash
# bench/core: the per-frame chain in C++ vs NumPy (same script, same cube) and vs FFTW alone.
# Usage: bash bench/core/run.sh [BUILD_DIR] [THREADS]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd); root=$(cd "$here/../.." && pwd)
build=${1:-$root/build}; threads=${2:-$(nproc)}
out=$(mktemp -d); trap 'rm -rf "$out"' EXIT
py=/usr/bin/python3
for radar in paper-16ch awr1843-usrr; do
  cpp=$("$build/bench/core/bench_core" "$root/configs/radars/$radar.json" "$out/$radar" "$threads" 3)
  np=$("$py" "$here/numpy_chain.py" --meta "$out/$radar/meta.json" --cube "$out/$radar/cube.npy" --rd "$out/$radar/rd.npy" --seconds 3)
  "$py" - "$cpp" "$np" <<'PY'
import json, sys
c, n = json.loads(sys.argv[1]), json.loads(sys.argv[2])
print(f"{c['radar']:>14}: C++ chain {c['chain_fps']:8.1f} frames/s ({c['threads']} threads) | NumPy {n['numpy_fps']:7.1f} frames/s"
      f" | speed-up {c['chain_fps']/n['numpy_fps']:5.1f}x (target >= 20x) | FFTW alone {c['fftw_only_fps']:8.1f} frames/s,"
      f" chain/FFTW time {c['fftw_only_fps']/c['chain_fps']:4.2f}x (target <= 3x) | RD rel. error vs NumPy {n['rd_relative_error']:.2e} (< 1e-4)")
PY
done

#!/usr/bin/env bash
# bench/train: the default R2-S2 model's training step (batch 16, full loss, Adam) and inference latency per
# frame, LibTorch C++ vs the same model and step in PyTorch Python (Debian python3-torch, same version),
# paper geometry (16-channel ULA, 4 inputs, 128 range x 48 Doppler bins).
# Usage: bash bench/train/run.sh [BUILD_DIR] [THREADS] [ROUNDS]
# Targets: C++ step <= 1.0x the Python step; inference <= 30 ms per frame on 2 cores.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd); root=$(cd "$here/../.." && pwd)
build=${1:-$root/build}; threads=${2:-2}; rounds=${3:-2}
py=/usr/bin/python3
# Alternate the two so a background load on the shared machine hits both alike; keep each one's best round.
results=()
for r in $(seq "$rounds"); do
  results+=("$("$build/bench/train/bench_train" --threads "$threads")")
  results+=("$(OMP_NUM_THREADS=$threads "$py" "$here/bench_train.py" --threads "$threads")")
done
"$py" - "${results[@]}" <<'PY'
import json, sys
rows = [json.loads(a) for a in sys.argv[1:]]
best = {}
for r in rows:
    b = best.setdefault(r["impl"], dict(r))
    b["step_s"] = min(b["step_s"], r["step_s"])
    b["inference_ms"] = min(b["inference_ms"], r["inference_ms"])
c, p = best["libtorch-cpp"], best["pytorch-python"]
print(f"model: {c['parameters']} parameters (Python {p['parameters']}), batch {c['batch']}, {c['threads']} threads")
print(f"training step : C++ {c['step_s']:.3f} s | Python {p['step_s']:.3f} s | C++/Python {c['step_s']/p['step_s']:.2f}x (target <= 1.0x)")
print(f"inference     : C++ {c['inference_ms']:.1f} ms/frame | Python {p['inference_ms']:.1f} ms/frame"
      f" | target <= 30 ms/frame on 2 cores: {'met' if c['inference_ms'] <= 30 else 'NOT met'}")
PY

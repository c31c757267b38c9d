#!/usr/bin/env bash
# bench/train: training step (batch 16, full loss, Adam) and inference per frame (single frame, and batch 16
# per frame) of R2-S2 model configurations, LibTorch C++ vs the same model and step in PyTorch Python (Debian
# python3-torch, same version), paper geometry (16-channel ULA, 4 inputs, 128 range x 48 Doppler bins).
# Usage: bash bench/train/run.sh [BUILD_DIR] [THREADS] [ROUNDS]
# BENCH_CONFIGS: ';'-separated flag sets (default below: the unet, equivariant unet and equivariant local
# models, each plain, with channels_last, and with bf16 where the CPU has AVX512-BF16; the local model at the width
# of configs/train/local.json, 64).
# Targets: C++ step <= 1.0x the Python step; inference <= 30 ms per frame on 2 cores (goal 10 ms).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd); root=$(cd "$here/../.." && pwd)
build=${1:-$root/build}; threads=${2:-2}; rounds=${3:-2}
py=/usr/bin/python3
# The allocator settings train/src/torch_util.cpp applies inside the C++ process, for Python too: with glibc's
# defaults every large activation is a fresh mmap and page faults dominate small models (the equivariant
# local model's Python inference was 5-50x slower from that alone), so the ratio would measure glibc.
export MALLOC_MMAP_THRESHOLD_=${MALLOC_MMAP_THRESHOLD_:-33554432} MALLOC_TRIM_THRESHOLD_=${MALLOC_TRIM_THRESHOLD_:-1073741824}
export MALLOC_TOP_PAD_=${MALLOC_TOP_PAD_:-268435456}
default_configs="--arch unet;--arch unet --equivariant 1;--arch unet --equivariant 1 --channels-last 1"
default_configs+=";--arch local --equivariant 1 --local-width 64;--arch local --equivariant 1 --local-width 64 --channels-last 1"
if grep -qw avx512_bf16 /proc/cpuinfo 2>/dev/null; then
  default_configs+=";--arch unet --equivariant 1 --bf16 1;--arch local --equivariant 1 --local-width 64 --bf16 1"
  default_configs+=";--arch local --equivariant 1 --local-width 64 --channels-last 1 --bf16 1"
fi
IFS=';' read -r -a configs <<< "${BENCH_CONFIGS:-$default_configs}"
results=()
for cfg in "${configs[@]}"; do
  read -r -a flags <<< "$cfg"
  # Alternate the two so a background load on the shared machine hits both alike; keep each one's best round.
  for r in $(seq "$rounds"); do
    results+=("$("$build/bench/train/bench_train" --threads "$threads" "${flags[@]}")")
    results+=("$(OMP_NUM_THREADS=$threads "$py" "$here/bench_train.py" --threads "$threads" "${flags[@]}")")
  done
done
"$py" - "${results[@]}" <<'PY'
import json, sys
rows = [json.loads(a) for a in sys.argv[1:]]
best = {}
for r in rows:
    key = (r["arch"], r["equivariant"], r["channels_last"], r["bf16"])
    b = best.setdefault(key, {}).setdefault(r["impl"], dict(r))
    for k in ("step_s", "inference_ms", "inference_min_ms", "batched_ms_per_frame"):
        b[k] = min(b[k], r[k])
    b["cells_per_s"] = max(b["cells_per_s"], r["cells_per_s"])
threads = rows[0]["threads"]
print(f"paper geometry (16 ch, 4 in, 128 x 48 cells), {threads} threads; best of each; C++/Py = ratio")
print("frame: single-frame inference, median of the frames (min in brackets); batched: batch of 16 per frame")
print("| model | params | step C++ s | step Py s | C++/Py | frame C++ ms | frame Py ms | C++/Py | batched C++ ms/frame | C++ Mcells/s |")
print("|---|---|---|---|---|---|---|---|---|---|")
for (arch, eq, cl, bf), impls in best.items():
    c, p = impls["libtorch-cpp"], impls["pytorch-python"]
    name = arch + (" eq" if eq else "") + (" channels_last" if cl else "") + (" bf16" if bf else "")
    print(f"| {name} | {c['parameters']} | {c['step_s']:.3f} | {p['step_s']:.3f} | {c['step_s']/p['step_s']:.2f} | "
          f"{c['inference_ms']:.2f} ({c['inference_min_ms']:.2f}) | {p['inference_ms']:.2f} ({p['inference_min_ms']:.2f}) | "
          f"{c['inference_ms']/p['inference_ms']:.2f} | "
          f"{c['batched_ms_per_frame']:.2f} | {c['cells_per_s']/1e6:.2f} |")
    if c["parameters"] != p["parameters"]:
        print(f"  WARNING: parameter counts differ (Python {p['parameters']})")
fast = min(v["libtorch-cpp"]["inference_ms"] for v in best.values())
print(f"fastest single-frame inference: {fast:.2f} ms (target <= 30 ms, goal 10 ms): {'met' if fast <= 30 else 'NOT met'}")
PY

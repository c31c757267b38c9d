#!/usr/bin/env bash
# One command from a fresh Debian 12 machine: install dependencies, build, and run the main job on built-in
# defaults. Output goes to ${R2S2_OUT:-out/main}.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
build_dir=${R2S2_BUILD_DIR:-build}
out=${R2S2_OUT:-out/main}
# Idle OpenMP threads sleep instead of spinning against the data-loader threads while training
# (docs/training.md); measured 265 s of training with it against 340 s without.
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-PASSIVE}
"$build_dir/tools/r2s2" demo --out "$out"
echo "main job done: open $out"

#!/usr/bin/env bash
# Configures and builds r2s2 (Release) into ${R2S2_BUILD_DIR:-build}.
set -euo pipefail
cd "$(dirname "$0")/.."
build_dir=${R2S2_BUILD_DIR:-build}
jobs=${R2S2_JOBS:-$(nproc)}
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release
cmake --build "$build_dir" -j "$jobs"

#!/usr/bin/env bash
# One command from a fresh Debian 12 machine: install dependencies, build, run the whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
build_dir=${R2S2_BUILD_DIR:-build}
ctest --test-dir "$build_dir" --output-on-failure -j "${R2S2_JOBS:-$(nproc)}" --timeout 900

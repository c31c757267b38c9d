#!/usr/bin/env bash
# One command from a fresh Debian 12 machine: install dependencies, build, and run the main job on built-in
# defaults. Output goes to ${R2S2_OUT:-out/main}.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
build_dir=${R2S2_BUILD_DIR:-build}
out=${R2S2_OUT:-out/main}
"$build_dir/tools/r2s2" demo --out "$out"
echo "main job done: open $out"

#!/usr/bin/env bash
# Installs the built r2s2 into a scratch prefix, then configures, builds and runs a consumer project
# that uses find_package(r2s2) and links r2s2::core.
set -euo pipefail
build_dir=$1; source_dir=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cmake --install "$build_dir" --prefix "$work/prefix" > "$work/install.log"
cmake -S "$source_dir/tests/consumer" -B "$work/build" -DCMAKE_PREFIX_PATH="$work/prefix" > "$work/configure.log"
cmake --build "$work/build" -j2 > "$work/build.log"
LD_LIBRARY_PATH="$work/prefix/lib:${LD_LIBRARY_PATH:-}" "$work/build/consumer" \
  "$work/prefix/share/r2s2/configs/radars/paper-16ch.json"

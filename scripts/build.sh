#!/usr/bin/env bash
# Configures and builds r2s2 (Release) into ${R2S2_BUILD_DIR:-build}. Uses ccache when it is installed.
# --sanitize[=address|thread] builds a sanitizer configuration instead (scripts/sanitizers/README.md):
#   address (the default): ASan + UBSan, into ${R2S2_BUILD_DIR:-build-asan}
#   thread: TSan, into ${R2S2_BUILD_DIR:-build-tsan}
set -euo pipefail
cd "$(dirname "$0")/.."
sanitize=
for arg in "$@"; do
  case $arg in
    --sanitize | --sanitize=address) sanitize=address ;;
    --sanitize=thread) sanitize=thread ;;
    *) echo "usage: scripts/build.sh [--sanitize[=address|thread]]" >&2; exit 2 ;;
  esac
done
launcher=()
command -v ccache >/dev/null 2>&1 && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
jobs=${R2S2_JOBS:-$(nproc)}
if [ -z "$sanitize" ]; then
  build_dir=${R2S2_BUILD_DIR:-build}
  cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release "${launcher[@]}"
  cmake --build "$build_dir" -j "$jobs"
  exit 0
fi

# The sanitizer configurations. env.sh sets the flags and the runtime options: the build needs the options
# too, because gtest_discover_tests runs each instrumented test binary once after linking it.
source scripts/sanitizers/env.sh "$sanitize"
build_dir=${R2S2_BUILD_DIR:-$R2S2_SANITIZE_BUILD_DIR}
# RelWithDebInfo (-O2 -g, NDEBUG as in Release): the tests see the code CI ships, at a speed the whole suite
# fits in CI, and -g gives the reports file:line.
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo "${launcher[@]}" \
  -DCMAKE_CXX_FLAGS="$R2S2_SANITIZE_FLAGS" -DCMAKE_C_FLAGS="$R2S2_SANITIZE_FLAGS" \
  -DR2S2_PYTHON="$R2S2_SANITIZE_PYTHON"
cmake --build "$build_dir" -j "$jobs" ${R2S2_SANITIZE_TARGETS:+--target $R2S2_SANITIZE_TARGETS}

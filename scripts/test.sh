#!/usr/bin/env bash
# One command from a fresh Debian 12 machine: install dependencies, build, run the whole test suite.
# --sanitize[=address|thread] does the same in a sanitizer configuration (scripts/sanitizers/README.md):
#   address (the default): the whole suite under ASan + UBSan + LSan, in build-asan
#   thread: the parallel code's tests (labels core, sim, scenes, pipeline) under TSan, in build-tsan
set -euo pipefail
cd "$(dirname "$0")/.."
sanitize_arg=
for arg in "$@"; do
  case $arg in
    --sanitize | --sanitize=address | --sanitize=thread) sanitize_arg=$arg ;;
    *) echo "usage: scripts/test.sh [--sanitize[=address|thread]]" >&2; exit 2 ;;
  esac
done
bash scripts/install-deps.sh
if [ -z "$sanitize_arg" ]; then
  bash scripts/build.sh
  build_dir=${R2S2_BUILD_DIR:-build}
  ctest --test-dir "$build_dir" --output-on-failure -j "${R2S2_JOBS:-$(nproc)}" --timeout 900
  exit 0
fi

bash scripts/build.sh "$sanitize_arg"
mode=address
[ "$sanitize_arg" = --sanitize=thread ] && mode=thread
source scripts/sanitizers/env.sh "$mode"
build_dir=${R2S2_BUILD_DIR:-$R2S2_SANITIZE_BUILD_DIR}
ctest_args=(--test-dir "$build_dir" --output-on-failure -j "${R2S2_JOBS:-$(nproc)}" --timeout 900)
if [ "$mode" = thread ]; then
  ctest "${ctest_args[@]}" "${R2S2_SANITIZE_TESTS[@]}" -E "$R2S2_SANITIZE_EXCLUDE"
  exit 0
fi

# consumer_find_package builds a fresh project against the installed (instrumented) libraries: CMake takes
# its flags from CXXFLAGS, and the consumer must be instrumented too, or ASan refuses to start because its
# runtime is not the first library loaded.
export CXXFLAGS="$R2S2_SANITIZE_FLAGS"
status=0
ctest "${ctest_args[@]}" "${R2S2_SANITIZE_TESTS[@]}" -E "$R2S2_SANITIZE_EXCLUDE|^python_pytest\$" || status=$?
# The Python module runs inside the uninstrumented /usr/bin/python3, so the ASan runtime must be preloaded,
# and libstdc++ with it: otherwise ASan finds no __cxa_throw to intercept and the first C++ exception aborts.
# Leak checking is off there: CPython and NumPy keep their allocations until exit by design.
if [ -f "$build_dir/python/r2s2/__init__.py" ]; then
  LD_PRELOAD="$(gcc -print-file-name=libasan.so) $(gcc -print-file-name=libstdc++.so)" \
  ASAN_OPTIONS="$ASAN_OPTIONS:detect_leaks=0" \
    ctest "${ctest_args[@]}" -R '^python_pytest$' || status=$?
fi
exit "$status"

# Sourced by scripts/build.sh and scripts/test.sh with MODE (address or thread): the compiler flags, build
# directory, test selection and runtime options of that sanitizer configuration. README.md says why each is so.
# shellcheck shell=bash disable=SC2034  # the variables are read by the scripts that source this file
r2s2_sanitizer_dir=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
# Pipeline.FixedSeedDatasetBytesArePinned pins the ADC bytes of the Release build: other flags round one
# sample of 1.2 million by one ADC count (-4 vs -5), so it fails in every other configuration without any
# sanitizer finding. The same generator runs instrumented in the other Pipeline tests.
R2S2_SANITIZE_EXCLUDE='^(Pipeline\.FixedSeedDatasetBytesArePinned)$'
case $1 in
  address)
    # UBSan beside ASan costs little; -fno-sanitize-recover makes every UB report fail its test.
    # _GLIBCXX_ASSERTIONS bounds-checks operator[] of std::vector/array/string, which ASan misses inside a
    # vector's capacity; it changes no ABI, so uninstrumented libraries (LibTorch, Embree) still link.
    R2S2_SANITIZE_FLAGS="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined -D_GLIBCXX_ASSERTIONS"
    R2S2_SANITIZE_BUILD_DIR=build-asan
    R2S2_SANITIZE_PYTHON=ON
    R2S2_SANITIZE_TARGETS=
    R2S2_SANITIZE_TESTS=()
    # R2S2_SANITIZE_SCOPE=ci: the subset CI runs (README.md): the core, scenes, sim and pipeline tests, without
    # the trainer and the Python module, whose instrumented build alone would take most of CI's 90 minutes.
    if [ "${R2S2_SANITIZE_SCOPE:-all}" = ci ]; then
      R2S2_SANITIZE_PYTHON=OFF
      R2S2_SANITIZE_TARGETS="r2s2_core_tests r2s2_sim_tests r2s2_scenes_tests r2s2_pipeline_tests"
      R2S2_SANITIZE_TESTS=(-L '^(core|sim|scenes|pipeline)$')
    fi
    export ASAN_OPTIONS="halt_on_error=1:abort_on_error=0:detect_leaks=1:check_initialization_order=1:strict_init_order=1:detect_stack_use_after_return=1:print_summary=1"
    export LSAN_OPTIONS="suppressions=$r2s2_sanitizer_dir/lsan.supp:print_suppressions=0"
    export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1:print_summary=1:suppressions=$r2s2_sanitizer_dir/ubsan.supp"
    ;;
  thread)
    R2S2_SANITIZE_FLAGS="-fsanitize=thread -fno-omit-frame-pointer"
    R2S2_SANITIZE_BUILD_DIR=build-tsan
    # The Python module and the trainer are outside the TSan subset (README.md: LibTorch's OpenMP is
    # uninstrumented); only the subset's test binaries are built.
    R2S2_SANITIZE_PYTHON=OFF
    R2S2_SANITIZE_TARGETS="r2s2_core_tests r2s2_sim_tests r2s2_scenes_tests r2s2_pipeline_tests"
    R2S2_SANITIZE_TESTS=(-L '^(core|sim|scenes|pipeline)$')
    export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:print_summary=1:suppressions=$r2s2_sanitizer_dir/tsan.supp"
    ;;
  *)
    echo "sanitizers/env.sh: unknown sanitizer '$1' (address or thread)" >&2
    return 2
    ;;
esac

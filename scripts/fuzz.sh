#!/usr/bin/env bash
# Fuzzes r2s2's file readers with libFuzzer (tests/fuzz/README.md): configures and builds build-fuzz (clang,
# ASan + UBSan), makes the seed corpus, runs each target, and exits non-zero when any target finds something.
#
#   bash scripts/fuzz.sh SECONDS [TARGET...]   fuzz every target (or those named) for SECONDS each
#   bash scripts/fuzz.sh --replay [TARGET...]  replay tests/fuzz/regressions/<target>/* (what ctest runs)
#   bash scripts/fuzz.sh --build               configure and build the targets only
#   --no-build before SECONDS or --replay uses the targets as built (e.g. while others edit the sources)
#
# Findings (crash, sanitizer report, leak, timeout, out-of-memory) land in build-fuzz/findings/<target>/ with
# the log. Environment: R2S2_FUZZ_BUILD_DIR (default build-fuzz), R2S2_FUZZ_JOBS (build jobs, default 2),
# R2S2_FUZZ_ARGS (extra libFuzzer flags, e.g. "-max_len=65536"), R2S2_FUZZ_TOLERATE (substrings of exception
# reports to let pass, e.g. "out_of_range.406": only to fuzz past a known, reported finding).
set -uo pipefail
cd "$(dirname "$0")/.." || exit 1
root=$PWD
build=${R2S2_FUZZ_BUILD_DIR:-build-fuzz}
jobs=${R2S2_FUZZ_JOBS:-2}
all_targets=(fuzz_radar_config fuzz_capture_description fuzz_npy fuzz_dca1000 fuzz_dataset_manifest fuzz_gltf
  fuzz_checkpoint_meta)

usage() {
  sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}

mode=fuzz seconds="" build_first=1
if [ "${1:-}" = --no-build ]; then
  build_first=0
  shift
fi
case ${1:-} in
  --replay) mode=replay ;;
  --build) mode=build ;;
  '' | -h | --help) usage ;;
  *) [[ $1 =~ ^[0-9]+$ ]] || usage; seconds=$1 ;;
esac
shift
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=("${all_targets[@]}")
for t in "${targets[@]}"; do
  [[ " ${all_targets[*]} " == *" $t "* ]] || { echo "fuzz.sh: unknown target '$t' (${all_targets[*]})" >&2; exit 2; }
done

# ---- configure and build -------------------------------------------------------------------------------------
# The libraries get fuzzer-no-link (coverage only); tests/fuzz/CMakeLists.txt links libFuzzer into the targets.
# -O1 -g without NDEBUG keeps r2s2's and Eigen's assertions; _GLIBCXX_ASSERTIONS bounds-checks operator[].
configure_and_build() {
  local flags="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -D_GLIBCXX_ASSERTIONS"
  local launcher=() generator=()
  command -v ccache >/dev/null 2>&1 && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
  [ ! -f "$build/CMakeCache.txt" ] && command -v ninja >/dev/null 2>&1 && generator=(-G Ninja)
  mkdir -p "$build"
  echo "fuzz.sh: configuring $build"
  if ! CC=clang CXX=clang++ cmake -S . -B "$build" "${generator[@]}" "${launcher[@]}" \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g" \
    -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_C_FLAGS="$flags" -DR2S2_FUZZ=ON -DR2S2_BUILD_TESTS=OFF -DR2S2_PYTHON=OFF \
    -DR2S2_SIM_NATIVE=OFF -DBUILD_SHARED_LIBS=OFF >"$build/configure.log" 2>&1; then
    tail -40 "$build/configure.log" >&2
    echo "fuzz.sh: configure failed (log: $build/configure.log)" >&2
    exit 1
  fi
  echo "fuzz.sh: building ${targets[*]} (-j$jobs)"
  if ! cmake --build "$build" -j "$jobs" --target "${targets[@]}" >"$build/build.log" 2>&1; then
    grep -E "error|Error" "$build/build.log" | head -40 >&2
    echo "fuzz.sh: build failed (log: $build/build.log)" >&2
    exit 1
  fi
}
if [ $build_first -eq 1 ] || [ "$mode" = build ]; then configure_and_build; fi
[ "$mode" = build ] && exit 0

# ---- runtime options -------------------------------------------------------------------------------------------
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:halt_on_error=1:abort_on_error=0:print_summary=1:detect_stack_use_after_return=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1:print_summary=1}
command -v llvm-symbolizer >/dev/null 2>&1 && export ASAN_SYMBOLIZER_PATH=${ASAN_SYMBOLIZER_PATH:-$(command -v llvm-symbolizer)}
export R2S2_SOURCE_DIR=$root
bin_of() { echo "$build/tests/fuzz/$1"; }

if [ "$mode" = replay ]; then
  failed=0
  for t in "${targets[@]}"; do
    if bash tests/fuzz/replay.sh "$(bin_of "$t")" "tests/fuzz/regressions/$t" >"$build/replay_$t.log" 2>&1; then
      echo "replay $t: ok ($(grep -c '^Executed ' "$build/replay_$t.log") inputs)"
    else
      echo "replay $t: FAILED (log: $build/replay_$t.log)"
      grep -E "FINDING|ERROR: |SUMMARY: |runtime error" "$build/replay_$t.log" | head -5 | sed 's/^/    /'
      failed=1
    fi
  done
  exit $failed
fi

# ---- fuzz --------------------------------------------------------------------------------------------------------
echo "fuzz.sh: making the seed corpus in $build/seeds"
if ! bash tests/fuzz/make_corpus.sh "$build/seeds" >"$build/corpus.log" 2>&1; then
  tail -20 "$build/corpus.log" >&2
  echo "fuzz.sh: making the seed corpus failed (log: $build/corpus.log)" >&2
  exit 1
fi
mkdir -p "$build/logs"
summary=()
failed=0
start=$(date +%s)
for t in "${targets[@]}"; do
  corpus=$build/corpus/$t seeds=$build/seeds/$t findings=$build/findings/$t log=$build/logs/$t.log
  mkdir -p "$corpus" "$seeds" "$findings"
  before=$(ls "$findings")
  args=(-max_total_time="$seconds" -rss_limit_mb=2048 -malloc_limit_mb=2048 -timeout=10 -print_final_stats=1
    -artifact_prefix="$findings/")
  [ -f "$build/seeds/$t.dict" ] && args+=(-dict="$build/seeds/$t.dict")
  echo "fuzz.sh: $t for ${seconds}s (log: $log)"
  # New inputs go to the first directory (kept between runs); the seeds are only read.
  # shellcheck disable=SC2086  # R2S2_FUZZ_ARGS is a list of flags
  timeout -k 10 $((seconds + 300)) "$(bin_of "$t")" "${args[@]}" ${R2S2_FUZZ_ARGS:-} "$corpus" "$seeds" >"$log" 2>&1
  rc=$?
  final_stat() { awk -v k="stat::$1:" '$1 == k { v = $2 } END { print v }' "$log"; }
  execs=$(final_stat number_of_executed_units) rate=$(final_stat average_exec_per_sec) rss=$(final_stat peak_rss_mb)
  cov=$(grep -oE 'cov: [0-9]+' "$log" | tail -1 | awk '{print $2}')
  new=$(comm -13 <(echo "$before") <(ls "$findings") | grep -v '^slow-unit-' | grep -v '\.log$' || true)
  result=ok
  if [ "$rc" -ne 0 ] || [ -n "$new" ]; then
    failed=1
    result="FINDING rc=$rc"
    for a in $new; do
      cp "$log" "$findings/$a.log"
      result="$result $findings/$a"
    done
    [ -z "$new" ] && cp "$log" "$findings/run-$(date +%Y%m%d-%H%M%S).log"
  fi
  line=$(printf '%-26s %12s execs %8s exec/s  cov %6s  peak %5s MB  %s' "$t" "${execs:-?}" "${rate:-?}" \
    "${cov:-?}" "${rss:-?}" "$result")
  echo "$line"
  if [ "$result" != ok ]; then
    grep -E "FINDING|ERROR: |SUMMARY: |runtime error|out-of-memory|timeout after" "$log" | head -4 | sed 's/^/    /'
  fi
  summary+=("$line")
done
echo
echo "fuzz.sh: ${seconds}s per target, $(($(date +%s) - start))s in all"
printf '%s\n' "${summary[@]}"
[ $failed -ne 0 ] && echo "fuzz.sh: findings saved under $build/findings/ (replay: TARGET FILE; keep one under tests/fuzz/regressions/TARGET/)"
exit $failed

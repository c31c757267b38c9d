#!/usr/bin/env bash
# Replays saved findings through one fuzz target: every file in DIR (README.md aside) runs once, and any
# crash, sanitizer report or uncaught exception fails. ctest (fuzz_regressions_*) and scripts/fuzz.sh --replay
# call this, so a crash the fuzzer once found stays a test.
#   bash tests/fuzz/replay.sh FUZZ_BINARY DIR
set -euo pipefail
bin=$1
dir=$2
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:halt_on_error=1:print_summary=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1:print_summary=1}
inputs=()
if [ -d "$dir" ]; then
  while IFS= read -r -d '' f; do inputs+=("$f"); done < <(find "$dir" -maxdepth 1 -type f ! -name '*.md' -print0 | sort -z)
fi
limits=(-rss_limit_mb=2048 -malloc_limit_mb=2048 -timeout=10)
if [ ${#inputs[@]} -eq 0 ]; then
  # Nothing saved yet: one empty input still shows the target starts and runs cleanly.
  echo "replay: no inputs in $dir; running the empty input"
  exec "$bin" "${limits[@]}" -runs=1
fi
echo "replay: ${#inputs[@]} inputs from $dir"
exec "$bin" "${limits[@]}" "${inputs[@]}"

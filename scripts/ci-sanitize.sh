#!/usr/bin/env bash
# CI's sanitizer job: the whole suite under ASan + UBSan (build-asan), then the parallel code's tests under
# TSan (build-tsan); scripts/sanitizers/README.md has the scope and the timings. Arguments pick the
# configurations (address, thread; default both). Both run even when the first fails, so one CI run reports
# every finding; the exit status is non-zero if either failed.
set -euo pipefail
cd "$(dirname "$0")/.."
modes=("$@")
[ "${#modes[@]}" -gt 0 ] || modes=(address thread)
status=0
for mode in "${modes[@]}"; do
  start=$SECONDS
  bash scripts/test.sh --sanitize="$mode" || status=1
  echo "ci-sanitize: $mode took $((SECONDS - start)) s"
done
exit "$status"

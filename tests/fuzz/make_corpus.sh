#!/usr/bin/env bash
# Builds the seed corpus of every fuzz target in OUTDIR/<target>/ (plus OUTDIR/<target>.dict) from valid files
# in the repository: radar presets, capture descriptions, reference scenes (pruned to a few objects), the
# shipped models' checkpoint metadata, and small synthesised .npy files and DCA1000 recordings.
#   bash tests/fuzz/make_corpus.sh OUTDIR
# The corpus is generated, never committed. Debian's /usr/bin/python3 is preferred (it has torch for the
# checkpoint seeds when python3-torch is installed).
set -euo pipefail
[ $# -eq 1 ] || { echo "usage: tests/fuzz/make_corpus.sh OUTDIR" >&2; exit 2; }
python=/usr/bin/python3
[ -x "$python" ] || python=python3
mkdir -p "$1"
exec "$python" "$(dirname "$0")/make_corpus.py" "$1"

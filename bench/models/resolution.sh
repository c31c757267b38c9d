#!/usr/bin/env bash
# Which part of the training-like condition costs a super-resolution model its two-target resolution
# (docs/results.md, "Resolution: the training-like condition, one factor at a time"). `r2s2 resolution` (100
# trials, 30 dB, sweep 0.5-70 deg) on the ideal condition and on the training-like one with its three factors
# (second target 6 dB weaker, a velocity anywhere in the unambiguous band, the dataset's device errors)
# switched on one at a time and all together. Prints a Markdown table and, with DOCS=1 (default), writes it
# into docs/results.md between its bench/models[resolution] markers.
#
# Usage: bash bench/models/resolution.sh [BUILD_DIR] [OUT_DIR]
#   BUILD_DIR holds tools/r2s2 (default build); OUT_DIR default BUILD_DIR/resolution-factors
# Environment: MODEL (default models/paper-16ch-superres.pt), DATA (dataset whose provenance.device errors
#   are used; default BUILD_DIR/bench-paper-small/data, made with bench/paper's command when absent),
#   THREADS (default 2), SEED (default 1), DOCS (default 1).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BUILD_DIR=${1:-build}
OUT=${2:-$BUILD_DIR/resolution-factors}
R2S2="$BUILD_DIR/tools/r2s2"
[ -x "$R2S2" ] || { echo "no $R2S2: build first (bash scripts/build.sh)" >&2; exit 1; }
MODEL=${MODEL:-$ROOT/models/paper-16ch-superres.pt}
DATA=${DATA:-$BUILD_DIR/bench-paper-small/data}
THREADS=${THREADS:-2}
SEED=${SEED:-1}
DOCS=${DOCS:-1}
[ -f "$MODEL" ] || { echo "no model $MODEL" >&2; exit 1; }
[ -f "$DATA/manifest.json" ] || DATA_ONLY=1 bash "$ROOT/bench/paper/run.sh" "$BUILD_DIR" small
mkdir -p "$OUT"
# Zero errors for each virtual channel, as many as the dataset records.
ZEROS=$(python3 -c 'import json, sys
d = json.load(open(sys.argv[1])).get("provenance", {}).get("device", {}).get("channel_gains_db")
sys.exit("%s: no provenance.device.channel_gains_db" % sys.argv[1]) if not d else print(",".join(["0"] * len(d)))' \
        "$DATA/manifest.json")
# The velocity cannot be exactly zero in the training-like condition; 1e-4 of v_max is well under a hundredth of a
# Doppler bin, so the targets sit on the zero-Doppler bin as in the ideal condition.
STILL=1e-4

# name | label | weaker (dB) | velocity fraction | device errors (1 = the dataset's)
VARIANTS="weak|second target 6 dB weaker|6|$STILL|0
moving|velocity anywhere in the unambiguous band|0|1|0
errors|the dataset's device errors|0|$STILL|1
weak_moving|weaker and moving|6|1|0
equal|moving, with device errors, equal powers|0|1|1
all|all three: the training-like condition|6|1|1"

"$R2S2" resolution --model "$MODEL" --data "$DATA" --out "$OUT/ideal" --snr-db 30 --trials 100 --ideal-only \
    --seed "$SEED" --threads "$THREADS" > "$OUT/ideal.log"
while IFS='|' read -r name label weak vel errors; do
  errs=()
  [ "$errors" = 1 ] || errs=(--gains-db "$ZEROS" --phases-deg "$ZEROS")
  "$R2S2" resolution --model "$MODEL" --data "$DATA" --out "$OUT/$name" --snr-db 30 --trials 100 \
      --weaker-target-db "$weak" --velocity-fraction "$vel" "${errs[@]}" --seed "$SEED" --threads "$THREADS" \
      > "$OUT/$name.log"
done <<< "$VARIANTS"

python3 - "$OUT" "$MODEL" "$DATA" "$SEED" "$VARIANTS" "${MODEL#$ROOT/}" > "$OUT/table.md" <<'PY'
import json, os, sys
out, model, data, seed, variants, model_name = sys.argv[1:]
METHODS = [("input_fft", "input FFT (4)"), ("full_fft", "full FFT (16)"), ("music", "MUSIC (4)"), ("burg", "Burg"),
           ("model", "model-completed")]
def row(label, cond):
    cells = []
    for key, _ in METHODS:
        v = cond["methods"][key]["min_separation_deg"]
        cells.append("not resolved" if v is None or v < 0 else "%.1f" % v)
    return "| %s | %s |" % (label, " | ".join(cells))
ideal_run = json.load(open(os.path.join(out, "ideal", "resolution.json")))
search = ideal_run["search"]
lines = ["Measured with `bash bench/models/resolution.sh` (model `%s`, device errors of `%s`, seed %s): the "
         "smallest separation in deg resolved in %g %% of %d trials at %g dB, sweep %g-%g deg." %
         (model_name, os.path.relpath(data), seed, 100 * ideal_run["required_probability"], ideal_run["trials"],
          ideal_run["snr_db"][0], search["min_separation_deg"], search["max_separation_deg"]), "",
         "| condition | " + " | ".join(h for _, h in METHODS) + " |", "|---" * (len(METHODS) + 1) + "|"]
ideal = ideal_run["conditions"]["ideal"]
lines.append(row("ideal (equal powers, zero Doppler, no device errors)", ideal))
for v in variants.splitlines():
    name, label = v.split("|")[:2]
    cond = json.load(open(os.path.join(out, name, "resolution.json")))["conditions"]["training_like"]
    lines.append(row(label, cond))
print("\n".join(lines))
PY
cat "$OUT/table.md"
if [ "$DOCS" = 1 ]; then
  python3 "$ROOT/bench/replace_block.py" --mark "bench/models[resolution]" --writer bench/models/resolution.sh "$ROOT/docs/results.md" "$OUT/table.md"
fi

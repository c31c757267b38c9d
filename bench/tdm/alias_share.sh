#!/usr/bin/env bash
# Share of range-Doppler signal cells (mean power over channels > 10 dB above the noise, noise = median
# |x|^2 / ln 2) that TDM disambiguation gives a nonzero alias hypothesis (2 Tx: an odd alias; 3 Tx: an alias
# that is not a multiple of 3), for small simulated datasets (paper-16ch, awr1843-usrr) and for the AWR1843
# road recording, imported as it is and with the data README's Tx phase offsets (37, 58 deg) calibrated out.
# Static returns of the recording (its radar stands still) have no alias: the share of nonzero hypotheses in
# the zero-Doppler column (bins D/2 +- 1) is an error rate. On the simulated datasets bench_tdm also scores
# the hypotheses against the paths' true aliases for several min_coherence values.
# Figures: docs/core.md, "TDM Doppler disambiguation".
#
#   bash bench/tdm/alias_share.sh [BUILD_DIR [OUT]]   (defaults build, BUILD_DIR/tdm-bench; writes OUT/results.json)
#
# Environment: R2S2_REAL_DATA (default ../shared/realdata beside the repository), SCENES (default 8),
# FRAMES_PER_SCENE (default 1), SEED (default 11), THREADS (default 2).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BUILD=${1:-$ROOT/build}
R2S2=$BUILD/tools/r2s2
BENCH=$BUILD/bench/tdm/bench_tdm
REAL=${R2S2_REAL_DATA:-$ROOT/../shared/realdata}
OUT=${2:-$BUILD/tdm-bench}
SCENES=${SCENES:-8}
FRAMES_PER_SCENE=${FRAMES_PER_SCENE:-1}
SEED=${SEED:-11}
THREADS=${THREADS:-2}
command -v jq >/dev/null || { echo "alias_share.sh: needs jq" >&2; exit 1; }
cmake --build "$BUILD" --target r2s2 bench_tdm -j "$THREADS" > /dev/null
mkdir -p "$OUT"

# Runs `r2s2 process --alias-stats` on every frame of a dataset and sums the counts; prints one JSON object.
dataset_share() {  # DATASET NAME
  local ds=$1 name=$2
  local radar="$OUT/$name.radar.json" frames
  jq '.radar' "$ds/manifest.json" > "$radar"
  frames=$(jq -r '.frames[].index' "$ds/manifest.json")
  : > "$OUT/$name.frames.jsonl"
  for i in $frames; do
    f=$(printf '%06d' "$i")
    "$R2S2" process --radar "$radar" --in "$ds/frames/$f.adc.npy" --out "$OUT/proc/$name" --alias-stats \
      --threads "$THREADS" > /dev/null
    jq -c . "$OUT/proc/$name/alias_stats.json" >> "$OUT/$name.frames.jsonl"
  done
  jq -s --arg name "$name" '{name: $name, frames: (map(.frames) | add), cells: (map(.cells) | add),
      signal_cells: (map(.signal_cells) | add), nonzero_cells: (map(.nonzero_cells) | add),
      zero_doppler_signal_cells: (map(.zero_doppler_signal_cells) | add),
      zero_doppler_nonzero_cells: (map(.zero_doppler_nonzero_cells) | add)}
    | .nonzero_share = (if .signal_cells > 0 then .nonzero_cells / .signal_cells else null end)
    | .zero_doppler_nonzero_share = (if .zero_doppler_signal_cells > 0
                                     then .zero_doppler_nonzero_cells / .zero_doppler_signal_cells else null end)' \
    "$OUT/$name.frames.jsonl"
}

results=()
truth=()
points=()
for radar in paper-16ch awr1843-usrr; do
  while read -r line; do points+=("$line"); done < <("$BENCH" --points "$ROOT/configs/radars/$radar.json")
done
echo '{"output": {"paths": true}}' > "$OUT/sim-options.json"
for radar in paper-16ch awr1843-usrr; do
  ds="$OUT/sim-$radar"
  "$R2S2" dataset --scenes "$SCENES" --frames-per-scene "$FRAMES_PER_SCENE" --radar "$ROOT/configs/radars/$radar.json" \
    --out "$ds" --seed "$SEED" --threads "$THREADS" --options "$OUT/sim-options.json" --quiet > /dev/null
  results+=("$(dataset_share "$ds" "sim-$radar")")
  while read -r line; do truth+=("$line"); done < <("$BENCH" "$ds" 0 0.5 0.6 0.7 0.8)
done

if [ -f "$REAL/awr1843-road/radar/6000.bin" ]; then
  CAPTURE=$ROOT/configs/captures/awr1843-road.json
  "$R2S2" import --capture "$CAPTURE" --input "$REAL/awr1843-road/radar" --out "$OUT/road" > /dev/null
  results+=("$(dataset_share "$OUT/road" "real-awr1843-road")")
  # Tx-only calibration from the README's offsets: Tx2 (slot 1) 37 deg, Tx3 (slot 2) 58 deg, all Rx alike.
  jq -n '{format: "r2s2-channel-calibration", format_version: 1, radar: "awr1843-usrr",
          reflector: {range_bin: 0, doppler_bin: 0, azimuth_deg: 0, elevation_deg: 0,
                      source: "Tx phase offsets of the data README (37, 58 deg)"},
          channels: [range(0; 3) as $t | range(0; 4) as $r | {tx: $t, rx: $r, magnitude: 1, phase_deg: ([0, 37, 58][$t])}]}' \
    > "$OUT/road-tx-calibration.json"
  "$R2S2" import --capture "$CAPTURE" --input "$REAL/awr1843-road/radar" --out "$OUT/road-txcal" \
    --calibration "$OUT/road-tx-calibration.json" > /dev/null
  results+=("$(dataset_share "$OUT/road-txcal" "real-awr1843-road-tx-calibrated")")
else
  echo "alias_share.sh: no real data at $REAL/awr1843-road/radar (set R2S2_REAL_DATA); simulated figures only" >&2
fi

printf '%s\n' "${truth[@]}" > "$OUT/truth.jsonl"
printf '%s\n' "${points[@]}" > "$OUT/points.jsonl"
printf '%s\n' "${results[@]}" | jq -s --argjson scenes "$SCENES" --argjson fps "$FRAMES_PER_SCENE" --argjson seed "$SEED" \
  --slurpfile truth "$OUT/truth.jsonl" --slurpfile points "$OUT/points.jsonl" \
  '{signal_threshold_db: 10, sim: {scenes: $scenes, frames_per_scene: $fps, seed: $seed}, datasets: ., truth: $truth,
    point_targets: $points}' > "$OUT/results.json"
jq -r '.datasets[] | "\(.name): \(.frames) frames, \(.signal_cells) signal cells, nonzero alias \(.nonzero_share * 1000 | round / 10) %; zero-Doppler column: \(.zero_doppler_signal_cells) cells, nonzero \(if .zero_doppler_nonzero_share == null then "-" else (.zero_doppler_nonzero_share * 1000 | round / 10 | tostring) end) %"' "$OUT/results.json"
jq -r '.truth[] | "truth \(.radar), min_coherence \(.min_coherence): right \(.right_share * 1000 | round / 10) % of \(.clear_truth_cells) cells; unaliased given h != 0 \(.unaliased_given_nonzero_share * 1000 | round / 10) %; aliased right \(.aliased_right_share * 1000 | round / 10) %, left at 0 \(.aliased_left_at_zero_share * 1000 | round / 10) %"' "$OUT/results.json"
jq -r '.point_targets[] | "points \(.radar), \(.snr_db) dB: right \(.right_share * 1000 | round / 10) %, above the gate \(.above_gate) of \(.targets), of those right \(if .above_gate_right_share == null then "-" else (.above_gate_right_share * 1000 | round / 10 | tostring) end) %"' "$OUT/results.json"
echo "wrote $OUT/results.json"

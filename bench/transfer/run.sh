#!/usr/bin/env bash
# Sim-to-real transfer study at small scale (docs/transfer.md): imports the AWR1843 road recording, splits it
# by time into real-train (frames 0..33) and real-test (34..48), fits the hardware model to real-train,
# simulates an awr1843-usrr dataset with the fit, runs `r2s2 transfer` for superres and sparse, and rewrites
# the results section of docs/transfer.md (tables, fit, plots under docs/transfer/).
#
#   bench/transfer/run.sh [OUT]     (default OUT: build/transfer-bench)
#
# Environment: R2S2 (binary, default build/tools/r2s2), R2S2_REAL_DATA (default ../shared/realdata beside
# the repository), RESULTS_ONLY (set: only rewrite the docs from OUT), SCENES, FRAMES_PER_SCENE, EPOCHS, FINETUNE_EPOCHS, BUDGETS, TASKS, THREADS,
# OMP_WAIT_POLICY (default PASSIVE), FINETUNE_MIX (default 0: r2s2 transfer --finetune-mix, the share of fine-tuning
# samples that are analytic plane waves with the fit's device errors; nonzero adds "-mixF" to OUT's default and to
# the docs markers' name), CALIBRATE (default 0; 1: r2s2 transfer --calibrate, every run and baseline on the array
# calibrated with the fitted device errors),
# RECIPE (unset: the default U-Net with bench/transfer/train.json, written between the results markers of
# docs/transfer.md; NAME: configs/train/NAME.json, default OUT build/transfer-bench-NAME, written between the
# results[NAME] markers; the real imports, the hardware fit and the simulated data are taken from
# build/transfer-bench when it has them, so both recipes see the same frames).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
R2S2=${R2S2:-$ROOT/build/tools/r2s2}
REAL=${R2S2_REAL_DATA:-$ROOT/../shared/realdata}
RECIPE=${RECIPE:-}
FINETUNE_MIX=${FINETUNE_MIX:-0}
CALIBRATE=${CALIBRATE:-0}
CALIBRATE_FLAG=()
[ "$CALIBRATE" = 1 ] && CALIBRATE_FLAG=(--calibrate)
MIX_TAG=""
[ "$FINETUNE_MIX" = 0 ] || MIX_TAG="-mix$FINETUNE_MIX"
if [ -n "$RECIPE" ]; then
  CONFIG=$ROOT/configs/train/$RECIPE.json
  OUT=${1:-$ROOT/build/transfer-bench-$RECIPE$MIX_TAG}
  MARK="results[$RECIPE$MIX_TAG]"
else
  CONFIG=$ROOT/bench/transfer/train.json
  OUT=${1:-$ROOT/build/transfer-bench$MIX_TAG}
  MARK="results${MIX_TAG:+[${MIX_TAG#-}]}"
fi
[ -f "$CONFIG" ] || { echo "run.sh: no training config $CONFIG" >&2; exit 1; }
# EPOCHS counts the sim run's dataset epochs; a recipe's analytic curriculum epochs come on top of them (the
# real-only and fine-tuning runs have none: r2s2 transfer trains them on real frames alone).
CURRICULUM_EPOCHS=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1])).get("curriculum", {}).get("epochs", 0))' "$CONFIG")
SCENES=${SCENES:-4}
FRAMES_PER_SCENE=${FRAMES_PER_SCENE:-4}
EPOCHS=${EPOCHS:-3}
FINETUNE_EPOCHS=${FINETUNE_EPOCHS:-2}
BUDGETS=${BUDGETS:-5,10,all}
TASKS=${TASKS:-superres sparse}
THREADS=${THREADS:-2}
# Idle OpenMP threads sleep instead of spinning against the loader threads (docs/training.md, "Speed").
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-PASSIVE}
RADAR=$ROOT/configs/radars/awr1843-usrr.json
CAPTURE=$ROOT/configs/captures/awr1843-road.json
DOC=$ROOT/docs/transfer.md
if [ ! -f "$REAL/awr1843-road/radar/6000.bin" ]; then
  echo "run.sh: no real data at $REAL/awr1843-road/radar (set R2S2_REAL_DATA)" >&2
  exit 1
fi
mkdir -p "$OUT"
start=$(date +%s)
if [ -n "$RECIPE" ]; then  # share the default run's imports, fit and simulation (same frames for both recipes)
  for d in real_train real_test sim; do
    [ -e "$OUT/$d" ] || [ ! -f "$ROOT/build/transfer-bench/$d/manifest.json" ] || ln -s "$ROOT/build/transfer-bench/$d" "$OUT/$d"
  done
  for f in fit.json fit.report.json; do
    [ -e "$OUT/$f" ] || [ ! -f "$ROOT/build/transfer-bench/$f" ] || cp "$ROOT/build/transfer-bench/$f" "$OUT/$f"
  done
fi
if [ -z "${RESULTS_ONLY:-}" ]; then  # RESULTS_ONLY=1: only rewrite docs/transfer.md from an existing OUT
stamp() { echo "[$(( $(date +%s) - start )) s] $*"; }

stamp "import real frames, split by time"
[ -f "$OUT/real_train/manifest.json" ] || "$R2S2" import --capture "$CAPTURE" --input "$REAL/awr1843-road/radar" \
  --out "$OUT/real_train" --first-frame 0 --frames 34 --validation-fraction 0.15 --threads "$THREADS" >/dev/null
[ -f "$OUT/real_test/manifest.json" ] || "$R2S2" import --capture "$CAPTURE" --input "$REAL/awr1843-road/radar" \
  --out "$OUT/real_test" --first-frame 34 --frames 15 --validation-fraction 0 --threads "$THREADS" >/dev/null

stamp "fit the hardware model to real-train"
[ -f "$OUT/fit.json" ] || "$R2S2" fit-hardware --real "$OUT/real_train" --radar "$RADAR" --out "$OUT/fit.json" --threads "$THREADS"

stamp "simulate $SCENES scenes x $FRAMES_PER_SCENE frames with the fit"
[ -L "$OUT/sim" ] || "$R2S2" dataset --scenes "$SCENES" --frames-per-scene "$FRAMES_PER_SCENE" --radar "$RADAR" --options "$OUT/fit.json" \
  --out "$OUT/sim" --seed 1 --threads "$THREADS" --quiet

for task in $TASKS; do
  stamp "transfer $task"
  rm -rf "$OUT/$task"
  "$R2S2" transfer --sim "$OUT/sim" --real-train "$OUT/real_train" --real-test "$OUT/real_test" --task "$task" \
    --out "$OUT/$task" --budgets "$BUDGETS" --config "$CONFIG" --epochs "$(( EPOCHS + CURRICULUM_EPOCHS ))" \
    --finetune-epochs "$FINETUNE_EPOCHS" --finetune-mix "$FINETUNE_MIX" "${CALIBRATE_FLAG[@]}" \
    --threads "$THREADS" --real-only-at-all-budgets >/dev/null
done
stamp "done"
echo $(( $(date +%s) - start )) > "$OUT/elapsed_s"
fi
elapsed=$(cat "$OUT/elapsed_s" 2>/dev/null || echo "?")
SIM_EPOCHS_TEXT="$EPOCHS epochs"
[ "$CURRICULUM_EPOCHS" = 0 ] || SIM_EPOCHS_TEXT="$CURRICULUM_EPOCHS analytic + $EPOCHS dataset epochs"

# Results section of docs/transfer.md (between the markers), plots copied beside it.
mkdir -p "$ROOT/docs/transfer"
first=$(echo $TASKS | awk '{print $1}')
for p in "$OUT/$first"/diagnostics/*.png; do cp "$p" "$ROOT/docs/transfer/"; done
{
  echo "<!-- $MARK:begin (written by bench/transfer/run.sh) -->"
  echo "Measured $(date -u +%Y-%m-%d) on $(nproc) cores in ${elapsed} s: ${SCENES} scenes x ${FRAMES_PER_SCENE} sim frames,"
  echo "real-train frames 0-33 (29 train, 5 val), real-test frames 34-48; sim run ${SIM_EPOCHS_TEXT}, real-only and"
  echo "fine-tuning ${FINETUNE_EPOCHS} epochs; budgets ${BUDGETS}; training config ${CONFIG#$ROOT/}" \
       "(command: \`${RECIPE:+RECIPE=$RECIPE }$([ "$CALIBRATE" = 1 ] && echo "CALIBRATE=1 ")SCENES=$SCENES FRAMES_PER_SCENE=$FRAMES_PER_SCENE EPOCHS=$EPOCHS FINETUNE_EPOCHS=$FINETUNE_EPOCHS ${MIX_TAG:+FINETUNE_MIX=$FINETUNE_MIX }bash bench/transfer/run.sh\`)."
  echo
  echo "### Hardware fit (real-train)"
  echo
  echo '```json'
  python3 - "$OUT/fit.report.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
keep = ["frames", "noise_sigma_counts", "noise_figure_db", "rms_counts", "peak_counts", "rms_dbfs", "clipped_fraction",
        "leakage_amplitude_counts", "leakage_over_noise_db", "tx_rx_leakage_db", "leakage_length_m",
        "leakage_fit_residual", "channel_cells"]
out = {k: (round(r[k], 3) if isinstance(r[k], float) else r[k]) for k in keep}
out["channel_gains_db"] = [round(v, 2) for v in r["channel_gains_db"]]
out["channel_phases_deg"] = [round(v, 1) for v in r["channel_phases_deg"]]
out["leakage_gains_db"] = [round(v, 2) for v in r["leakage_gains_db"]]
out["leakage_phases_deg"] = [round(v, 1) for v in r["leakage_phases_deg"]]
print(json.dumps(out, indent=1))
PY
  echo '```'
  for task in $TASKS; do
    echo
    echo "### Task \`$task\`"
    echo
    cat "$OUT/$task/transfer.md"
  done
  echo
  echo "### Domain gap (task \`$first\`'s diagnostics: sim validation vs real-test frames)"
  echo
  for p in amplitude_histogram noise_floor_vs_range power_vs_range power_vs_azimuth rd_occupancy range_azimuth; do
    echo "![$p](transfer/$p.png)"
    echo
  done
  echo "<!-- $MARK:end -->"
} > "$OUT/results.md"
python3 "$ROOT/bench/replace_block.py" "$DOC" "$OUT/results.md" "<!-- $MARK:begin" "<!-- $MARK:end -->"
echo "updated $DOC"

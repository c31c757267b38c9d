#!/usr/bin/env bash
# The paper's experiments on synthetic urban + highway data (issue 6, bench/paper):
#   super-resolution 4 -> 16, sparse 4 -> 16, random missing 1..8 (metrics per number missing),
#   and the loss ablation (L_rd only vs L_rd + L_bf) on super-resolution and sparse.
# Usage: bash bench/paper/run.sh [BUILD_DIR] [SCALE] [OUT_DIR]
#   BUILD_DIR  holds tools/r2s2 (default: build)
#   SCALE      small (what docs/results.md reports) or paper (larger; documented, not run here)
#   OUT_DIR    default: BUILD_DIR/bench-paper-SCALE. A rerun reuses the dataset and finished runs.
# Environment: THREADS (default 2: the cores the run may use), JOBS (default 2: trainings that run at once, each
#   with THREADS / JOBS LibTorch threads, at least 1; see below), OMP_WAIT_POLICY (default PASSIVE, see
#   docs/training.md), DOCS (default 1:
#   rewrite the generated part of docs/results.md, between its bench/paper markers; 0 = leave the docs alone),
#   RECIPE (default paper: the training config configs/train/RECIPE.json every run starts from; a recipe other
#   than paper writes its own block of docs/results.md, between bench/paper[RECIPE] markers, and its default
#   OUT_DIR is BUILD_DIR/bench-paper-SCALE-RECIPE; it reuses BUILD_DIR/bench-paper-SCALE/data when present),
#   DATA_ONLY (1: make the dataset and stop), EPOCHS (default: the preset's; dataset epochs per run, a recipe's
#   curriculum epochs come on top; the docs block's command line names it when set).
set -euo pipefail

BUILD_DIR=${1:-build}
SCALE=${2:-small}
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
RECIPE=${RECIPE:-paper}
CONFIG="$ROOT/configs/train/$RECIPE.json"
[ -f "$CONFIG" ] || { echo "no training recipe $CONFIG" >&2; exit 1; }
if [ "$RECIPE" = paper ]; then SUFFIX=""; MARK="bench/paper"; else SUFFIX="-$RECIPE"; MARK="bench/paper[$RECIPE]"; fi
OUT=${3:-$BUILD_DIR/bench-paper-$SCALE$SUFFIX}
THREADS=${THREADS:-2}
JOBS=${JOBS:-2}
[[ "$JOBS" =~ ^[1-9][0-9]*$ ]] || { echo "JOBS must be a positive integer, not '$JOBS'" >&2; exit 1; }
JOB_THREADS=$(( THREADS / JOBS > 0 ? THREADS / JOBS : 1 ))
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-PASSIVE}
R2S2="$BUILD_DIR/tools/r2s2"
[ -x "$R2S2" ] || { echo "no $R2S2: build first (cmake -S . -B build && make -C build -j2)" >&2; exit 1; }

# Scale presets. Frames are taken FRAME_RATE per second of each scene's 4 s, so they are not near-duplicates.
# Seed 1 puts both kinds in the small scale's validation split (scenes 1, 2, 3, 17, 20, 23: four highway,
# two urban); it was chosen from the split alone, before any training. The small preset's short schedule
# takes larger steps than the paper's learning rate (3.141e-4 to 3.141e-7, for 30 epochs of 8000 frames).
DATA_SEED=1
EPOCHS_SET=${EPOCHS:-}
case "$SCALE" in
  small) SCENES=24;  FRAMES=8;  FRAME_RATE=2;  VAL_FRACTION=0.25; EPOCHS=10; BATCH=8;  LR=1e-3:1e-6 ;;
  paper) SCENES=200; FRAMES=40; FRAME_RATE=10; VAL_FRACTION=0.2;  EPOCHS=30; BATCH=16; LR=3.141e-4:3.141e-7 ;;
  *) echo "SCALE must be small or paper, not '$SCALE'" >&2; exit 1 ;;
esac
MAX_MISSING=8
if [ -n "$EPOCHS_SET" ]; then
  [[ "$EPOCHS_SET" =~ ^[1-9][0-9]*$ ]] || { echo "EPOCHS must be a positive integer, not '$EPOCHS_SET'" >&2; exit 1; }
  EPOCHS=$EPOCHS_SET
fi

mkdir -p "$OUT/configs" "$OUT/runs" "$OUT/eval"
start=$(date +%s)
DATA="$OUT/data"
# Another recipe at the same scale trains on the very same frames: share the dataset instead of simulating again.
if [ -n "$SUFFIX" ] && [ ! -e "$DATA" ] && [ -f "$BUILD_DIR/bench-paper-$SCALE/data/manifest.json" ]; then
  ln -s "$(cd "$BUILD_DIR/bench-paper-$SCALE/data" && pwd)" "$DATA"
fi
LOG="$OUT/commands.log"
run() { echo "+ $*" | tee -a "$LOG" >&2; /usr/bin/time -f "  %e s wall" -a -o "$LOG" "$@"; }

echo "recipe $RECIPE ($CONFIG), scale $SCALE: $SCENES scenes x $FRAMES frames (urban,highway), val fraction $VAL_FRACTION," \
     "$EPOCHS epochs, batch $BATCH, threads $THREADS, $JOBS trainings at once with $JOB_THREADS LibTorch threads each" \
     | tee -a "$LOG"

# 1. Dataset: procedural urban + highway scenes, simulated with the paper radar, split by scene.
# (A shared dataset, linked above, was made by this very command under the default recipe's OUT_DIR.)
[ -L "$DATA" ] || run "$R2S2" dataset --radar "$ROOT/configs/radars/paper-16ch.json" --kinds urban,highway \
    --scenes "$SCENES" --frames-per-scene "$FRAMES" --frame-rate "$FRAME_RATE" --val-fraction "$VAL_FRACTION" \
    --seed "$DATA_SEED" --out "$DATA" --threads "$THREADS" --quiet
[ "${DATA_ONLY:-0}" = 1 ] && exit 0  # DATA_ONLY=1: only this step (bench/paper/ablation.sh, bench/models/train.sh)

# 2. One config per run, from the recipe; only task, loss switches, epochs, batch and the learning-rate
#    schedule change (the paper recipe takes the scale's schedule; another recipe keeps its own learning rates
#    and batch size, which were chosen for it).
#    name task loss(full|rd) energy(map|cell)
RUNS="superres superres full map
superres_rd superres rd map
superres_cell superres full cell
sparse sparse full map
sparse_rd sparse rd map
sparse_cell sparse full cell
missing missing full map"
# A recipe without energy terms (weights 0) has no energy reading to ablate: its _cell runs would repeat the
# main ones, so they are left out (bench/paper/ablation.sh adds the terms back in both readings).
if python3 -c 'import json,sys; l=json.load(open(sys.argv[1]))["loss"]; sys.exit(0 if l.get("rd_energy",1)+l.get("bf_energy",1) > 0 else 1)' "$CONFIG"; then
  :
else
  RUNS=$(printf '%s\n' "$RUNS" | grep -v '_cell ')
fi
while read -r name task loss energy; do
  python3 - "$CONFIG" "$OUT/configs/$name.json" "$task" "$loss" "$EPOCHS" "$BATCH" \
      "$MAX_MISSING" "$LR" "$RECIPE" "$energy" <<'PY'
import json, sys
src, dst, task, loss, epochs, batch, max_missing, lr, recipe, energy = sys.argv[1:]
c = json.load(open(src))
if recipe == "paper":
    c["optimizer"]["lr_start"], c["optimizer"]["lr_end"] = (float(v) for v in lr.split(":"))
    c["batch_size"] = int(batch)
c["loss"]["energy"] = energy
c["task"]["name"] = task
c["task"]["max_missing"] = int(max_missing)
# The preset counts dataset epochs; a recipe's analytic curriculum epochs come on top of them.
c["epochs"] = int(epochs) + c.get("curriculum", {}).get("epochs", 0)
if loss == "rd":  # Table 1's "L_rd only": switch off every beamformer term
    for k in ("bf_rec", "bf_energy", "bf_tv"):
        c["loss"][k] = 0.0
json.dump(c, open(dst, "w"), indent=2, sort_keys=True)
PY
done <<< "$RUNS"

# 3. Train each model (skipped when its run finished before), JOBS at a time. The small models' steps are too
#    short for two LibTorch threads to share well: on 2 cores, two 1-thread trainings side by side finish a
#    superres epoch each in 3.7 s, one 2-thread training in 3.1 s (docs/results.md). The thread count changes
#    float rounding only, not the seeds or the draws. The longest run (missing) starts first. Each training's
#    output goes to OUT/logs/NAME.log, its command and wall time to the commands log.
mkdir -p "$OUT/logs"
train_one() {
  local name=$1 task=$2
  local cmd=("$R2S2" train --data "$DATA" --task "$task" --config "$OUT/configs/$name.json" --out "$OUT/runs/$name"
             --threads "$JOB_THREADS" --no-progress)
  rm -rf "$OUT/runs/$name"
  echo "+ ${cmd[*]} (log: $OUT/logs/$name.log)" >&2
  local t0=$SECONDS
  "${cmd[@]}" > "$OUT/logs/$name.log" 2>&1 || { echo "training $name failed: see $OUT/logs/$name.log" >&2; return 1; }
  touch "$OUT/runs/$name/done"
  printf '+ %s\n  %s s wall\n' "${cmd[*]}" "$(( SECONDS - t0 ))" >> "$LOG"  # one write: jobs do not interleave
}
pending=$( { printf '%s\n' "$RUNS" | grep '^missing '; printf '%s\n' "$RUNS" | grep -v '^missing '; } || true)
failed=0
while read -r name task loss energy; do
  if [ -f "$OUT/runs/$name/done" ]; then echo "reuse $OUT/runs/$name" >&2; continue; fi
  while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do wait -n || failed=1; done
  [ "$failed" = 0 ] || break
  train_one "$name" "$task" &
done <<< "$pending"
while [ "$(jobs -rp | wc -l)" -gt 0 ]; do wait -n || failed=1; done
[ "$failed" = 0 ] || { echo "bench/paper: a training failed; finished runs are kept, a rerun resumes" >&2; exit 1; }

# 4. Evaluate on the validation split against the baselines and the oracle_gated reference (every figure with its
#    95 % bootstrap interval over scenes; docs/training.md, "Metrics").
for name in superres superres_rd superres_cell sparse sparse_rd sparse_cell; do
  [ -d "$OUT/runs/$name" ] || continue
  run "$R2S2" eval --model "$OUT/runs/$name/best.pt" --data "$DATA" --split val --out "$OUT/eval/$name" \
      --images 1 --threads "$THREADS"
done
run "$R2S2" eval --model "$OUT/runs/missing/best.pt" --data "$DATA" --split val --out "$OUT/eval/missing" \
    --images 1 --threads "$THREADS"
for k in $(seq 1 "$MAX_MISSING"); do
  run "$R2S2" eval --model "$OUT/runs/missing/best.pt" --data "$DATA" --split val --out "$OUT/eval/missing_k$k" \
      --missing-count "$k" --images 0 --threads "$THREADS"
done

# 5. Tables.
python3 "$ROOT/bench/paper/tables.py" "$OUT" "$MAX_MISSING" > "$OUT/results.md"
cat "$OUT/results.md"

# 6. The generated part of docs/results.md (between the markers), with the date, machine and wall time.
if [ "${DOCS:-1}" = 1 ]; then
  elapsed=$(( $(date +%s) - start ))
  {
    echo "<!-- $MARK:begin (written by bench/paper/run.sh; do not edit by hand) -->"
    echo "Measured $(date -u +%Y-%m-%d) with \`RECIPE=$RECIPE ${EPOCHS_SET:+EPOCHS=$EPOCHS_SET }bash bench/paper/run.sh $BUILD_DIR $SCALE\` on $(nproc) cores" \
         "($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')), threads $THREADS; this run took" \
         "${elapsed} s (steps already finished in OUT are reused and not counted)."
    echo
    cat "$OUT/results.md"
    echo "<!-- $MARK:end -->"
  } > "$OUT/results.docs.md"
  python3 "$ROOT/bench/replace_block.py" "$ROOT/docs/results.md" "$OUT/results.docs.md" \
      "<!-- $MARK:begin" "<!-- $MARK:end -->"
  echo "updated $ROOT/docs/results.md" >&2
fi

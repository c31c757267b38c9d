#!/usr/bin/env bash
# Whether analytic plane-wave samples mixed into the awr1843-usrr fine-tuning (curriculum.mix_fraction, with
# the device errors fitted to the recording: curriculum.device_from) keep the shipped models' plane-wave
# completion without costing them on the recording (docs/training.md, "Shipped models").
#
# For each task (superres, sparse), mixing fraction and seed: the fine-tune of bench/models/train.sh (10 epochs
# on the recording's training frames 0..33, from its sim-pretrained run) with the recipe's curriculum reduced
# to `epochs` 0 and that `mix_fraction`; then r2s2 eval on the held-out frames 34..48, and the shipped-models
# plane-wave check (tests/train/shipped_models_test.cpp, R2S2_MODELS_DIR) on the result. Fraction 0 with seed 1
# is exactly the shipped model's fine-tune. One more row per task scores the sim-pretrained model itself. Prints a Markdown table (means over seeds with 95 % t intervals)
# and, with DOCS=1 (default), writes it into docs/training.md between its bench/models[finetune_mix] markers.
#
# Usage: bash bench/models/finetune_mix.sh [BUILD_DIR] [OUT_DIR]
#   BUILD_DIR holds tools/r2s2 and the tests (default build); OUT_DIR default BUILD_DIR/finetune-mix
# Environment: MIXES (default "0 0.25 0.5"), SEEDS (default "1 2 3"), TASKS (default "superres sparse"),
#   WORK (bench/models/train.sh's, default BUILD_DIR/models-train: its awr1843-usrr-TASK-sim runs are the
#   starting points), THREADS (default 2), DOCS (default 1), CALIBRATE (default 1: the fine-tunes calibrate the
#   array with the fitted simulation's device errors, as bench/models/train.sh's do). Reruns reuse finished
#   fine-tunes.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BUILD_DIR=${1:-build}
OUT=${2:-$BUILD_DIR/finetune-mix}
R2S2="$BUILD_DIR/tools/r2s2"
TESTS="$BUILD_DIR/tests/train/r2s2_train_tests"
[ -x "$R2S2" ] && [ -x "$TESTS" ] || { echo "no $R2S2 or $TESTS: build first (bash scripts/build.sh)" >&2; exit 1; }
MIXES=${MIXES:-"0 0.25 0.5"}
SEEDS=${SEEDS:-"1 2 3"}
TASKS=${TASKS:-"superres sparse"}
WORK=${WORK:-$BUILD_DIR/models-train}
THREADS=${THREADS:-2}
DOCS=${DOCS:-1}
CALIBRATE=${CALIBRATE:-1}
TRANSFER="$BUILD_DIR/transfer-bench"
CALIBRATION=()
[ "$CALIBRATE" = 1 ] && CALIBRATION=(--calibrate --calibration-from "$TRANSFER/sim")
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-PASSIVE}
for task in $TASKS; do
  [ -f "$WORK/runs/awr1843-usrr-$task-sim/best.pt" ] ||
    { echo "no $WORK/runs/awr1843-usrr-$task-sim/best.pt: run bash bench/models/train.sh first" >&2; exit 1; }
done
mkdir -p "$OUT"

# score DIR TASK: DIR/models/awr1843-usrr-TASK.pt on the held-out frames and through the plane-wave check.
score() {
  local dir=$1 task=$2
  "$R2S2" eval --model "$dir/models/awr1843-usrr-$task.pt" --data "$TRANSFER/real_test" --split all \
      --out "$dir/eval" --images 0 --threads "$THREADS" --no-baselines > "$dir/eval.log" 2>&1
  # The shipped card, pointing at this checkpoint: the check reads its radar, task and device errors.
  python3 - "$ROOT/models/awr1843-usrr-$task.json" "$dir/models/awr1843-usrr-$task.json" "awr1843-usrr-$task.pt" <<'PY'
import json, sys
c = json.load(open(sys.argv[1]))
c["checkpoint"] = sys.argv[3]
json.dump(c, open(sys.argv[2], "w"), indent=2)
PY
  # The check's own assertions expect the paper-16ch models too; only its printed figures are read here.
  R2S2_MODELS_DIR="$dir/models" "$TESTS" --gtest_filter='ShippedModels.CompletedPlane*' 2>&1 |
      grep " az " > "$dir/planewave.txt" || true
}

for task in $TASKS; do
  # The sim-pretrained model itself, before any real frame: where the fine-tunes start.
  dir="$OUT/$task-pretrained"
  if [ ! -f "$dir/done" ]; then
    mkdir -p "$dir/models"
    "$R2S2" export-model --model "$WORK/runs/awr1843-usrr-$task-sim/best.pt" --out "$dir/models/awr1843-usrr-$task.pt" > /dev/null
    score "$dir" "$task"
    touch "$dir/done"
  fi
  for mix in $MIXES; do
    for seed in $SEEDS; do
      dir="$OUT/$task-mix$mix-seed$seed"
      mkdir -p "$dir/models"
      # bench/models/train.sh's fine-tune (FINETUNE_EPOCHS 10) with this fraction and seed.
      python3 "$ROOT/bench/models/recipe_config.py" "$ROOT/configs/train/local-curriculum.json" "$dir/config.json" \
          "$task" --epochs 10 --seed "$seed" --finetune --mix "$mix" --device-from "$TRANSFER/sim" "${CALIBRATION[@]}"
      if [ ! -f "$dir/done" ]; then
        rm -rf "$dir/run"
        "$R2S2" train --data "$TRANSFER/real_train" --task "$task" --config "$dir/config.json" --out "$dir/run" \
            --threads "$THREADS" --no-progress --init "$WORK/runs/awr1843-usrr-$task-sim/best.pt" > "$dir/train.log" 2>&1
        "$R2S2" export-model --model "$dir/run/best.pt" --out "$dir/models/awr1843-usrr-$task.pt" > /dev/null
        score "$dir" "$task"
        touch "$dir/done"
      fi
    done
  done
done

CALIBRATE="$CALIBRATE" python3 - "$OUT" "$TASKS" "$MIXES" "$SEEDS" > "$OUT/table.md" <<'PY'
import json, math, os, re, sys
out, tasks, mixes, seeds = sys.argv[1], sys.argv[2].split(), sys.argv[3].split(), sys.argv[4].split()
T975 = {1: 12.706, 2: 4.303, 3: 3.182, 4: 2.776, 5: 2.571, 6: 2.447, 7: 2.365, 8: 2.306, 9: 2.262}
def ci(xs, fmt):
    m = sum(xs) / len(xs)
    if len(xs) < 2:
        return fmt % m
    s = math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1))
    h = T975.get(len(xs) - 1, 1.96) * s / math.sqrt(len(xs))
    return (fmt + " [" + fmt + ", " + fmt + "]") % (m, m - h, m + h)
print("| task | mix fraction | real BF L1 | real BF PSNR (dB) | real signal BF L1 | plane-wave completion error (worst angle) | beam peak off (deg, worst angle) |")
print("|---|---|---|---|---|---|---|")
line = re.compile(r" az (-?[0-9.]+): trained error ([0-9.]+) peak (-?[0-9.]+);")
for task in tasks:
    for mix in ["pretrained"] + mixes:
        l1, psnr, sig, err, off = [], [], [], [], []
        for seed in (["-"] if mix == "pretrained" else seeds):
            d = "%s/%s-pretrained" % (out, task) if mix == "pretrained" else "%s/%s-mix%s-seed%s" % (out, task, mix, seed)
            m = json.load(open(d + "/eval/metrics.json"))["methods"]["model"]
            l1.append(m["bf_l1"]); psnr.append(m["bf_psnr_db"]); sig.append(m["signal_bf_l1"])
            pts = [line.search(s) for s in open(d + "/planewave.txt")]
            pts = [(float(p.group(1)), float(p.group(2)), float(p.group(3))) for p in pts if p]
            if not pts:
                sys.exit(d + "/planewave.txt: no plane-wave figures (did the check run?)")
            err.append(max(e for _, e, _ in pts)); off.append(max(abs(pk - az) for az, _, pk in pts))
        label = "sim-pretrained, not fine-tuned" if mix == "pretrained" else mix
        print("| %s | %s | %s | %s | %s | %s | %s |" % (task, label, ci(l1, "%.3f"), ci(psnr, "%.2f"), ci(sig, "%.3f"),
              ci(err, "%.2f"), ci(off, "%.1f")))
print()
print("Measured with `bash bench/models/finetune_mix.sh` (seeds %s; intervals: 95 %% t intervals over seeds). Real: "
      "the recording's held-out frames 34..48. Plane wave: the shipped-models check (40 dB, superres at -30..30 deg, "
      "sparse at broadside), whose tolerances are completion error 0.8 and peak 1.6 deg; the untrained control "
      "scores 1.00. Calibrated: %s." % (", ".join(seeds), "yes, with the fitted simulation's device errors"
                                          if os.environ.get("CALIBRATE", "1") == "1" else "no"))
PY
cat "$OUT/table.md"
if [ "$DOCS" = 1 ]; then
  python3 "$ROOT/bench/replace_block.py" --mark "bench/models[finetune_mix]" --writer bench/models/finetune_mix.sh "$ROOT/docs/training.md" "$OUT/table.md"
fi

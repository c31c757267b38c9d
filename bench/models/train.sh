#!/usr/bin/env bash
# Trains the pretrained models that models/ ships and writes each one's card (models/NAME.json):
#   paper-16ch-superres, paper-16ch-sparse, paper-16ch-missing
#       on bench/paper's small dataset (24 procedural scenes, data seed 1), validated on its held-out scenes;
#   awr1843-usrr-superres, awr1843-usrr-sparse
#       pretrained on bench/transfer's simulated awr1843-usrr dataset (hardware fitted to real-train), then
#       fine-tuned on the shared road recording's training frames only (0..33), validated on frames 34..48.
# Each model is the run's best checkpoint without its optimizer state (r2s2 export-model).
#
# Usage: bash bench/models/train.sh [BUILD_DIR]        (default build)
# Environment: RECIPE (default local-curriculum: configs/train/RECIPE.json), EPOCHS (default: the recipe's),
#   FINETUNE_EPOCHS (default 10), FINETUNE_MIX_SUPERRES and FINETUNE_MIX_SPARSE (awr1843 fine-tunes' analytic
#   share, default 0.25 each), CALIBRATE (default 1: the awr1843 runs calibrate the array with the device
#   errors fitted to the recording, data.calibrate; 0 = uncalibrated), THREADS (default 2), WORK (default BUILD_DIR/models-train), MODELS (only these
#   names, space separated; default all five). Reruns skip finished runs. Needs the datasets of
#   bench/paper/run.sh (small) and bench/transfer/run.sh; it makes them with those scripts' own commands when
#   they are absent.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BUILD_DIR=${1:-build}
R2S2="$BUILD_DIR/tools/r2s2"
[ -x "$R2S2" ] || { echo "no $R2S2: build first (bash scripts/build.sh)" >&2; exit 1; }
RECIPE=${RECIPE:-local-curriculum}
CONFIG="$ROOT/configs/train/$RECIPE.json"
THREADS=${THREADS:-2}
FINETUNE_EPOCHS=${FINETUNE_EPOCHS:-10}
# Share of analytic frames in each awr1843 fine-tune (bench/models/finetune_mix.sh, docs/training.md "Shipped
# models"): with the calibrated array, a fine-tune on the recording's frames alone loses the plane-wave check
# (superres), a quarter of analytic frames keeps it.
FINETUNE_MIX_SUPERRES=${FINETUNE_MIX_SUPERRES:-0.25}
FINETUNE_MIX_SPARSE=${FINETUNE_MIX_SPARSE:-0.25}
CALIBRATE=${CALIBRATE:-1}
WORK=${WORK:-$BUILD_DIR/models-train}
MODELS=${MODELS:-"paper-16ch-superres paper-16ch-sparse paper-16ch-missing awr1843-usrr-superres awr1843-usrr-sparse"}
REAL=${R2S2_REAL_DATA:-$ROOT/../shared/realdata}
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-PASSIVE}
mkdir -p "$WORK" "$ROOT/models"
LOG="$WORK/commands.log"
run() { echo "+ $*" | tee -a "$LOG" >&2; "$@"; }

PAPER_DATA="$BUILD_DIR/bench-paper-small/data"
DATA_SEED=1
[ -f "$PAPER_DATA/manifest.json" ] || DATA_ONLY=1 bash "$ROOT/bench/paper/run.sh" "$BUILD_DIR" small
TRANSFER="$BUILD_DIR/transfer-bench"
needs_real=0
for name in $MODELS; do case "$name" in awr1843-*) needs_real=1 ;; esac; done
if [ "$needs_real" = 1 ] && [ ! -f "$TRANSFER/sim/manifest.json" ]; then
  echo "no $TRANSFER/sim: run bench/transfer/run.sh first (it imports the recording and simulates the fit)" >&2
  exit 1
fi

# config NAME TASK [EPOCHS] [FINETUNE] [MIX]: the recipe with the task (and epochs) set, in WORK/NAME.json. A
# fine-tuning run (FINETUNE=1) has no analytic epochs; MIX > 0 keeps that share of analytic frames, with the
# fitted simulation's device errors (bench/models/recipe_config.py). With CALIBRATE=1 the awr1843 runs
# calibrate: the simulation with its own errors, the recording with the simulation's.
config() {
  local extra=()
  [ -n "${3:-}" ] && extra+=(--epochs "$3")
  [ "${4:-0}" = 1 ] && extra+=(--finetune --mix "${5:-0}" --device-from "$TRANSFER/sim")
  if [ "$CALIBRATE" = 1 ]; then
    case "$1" in
      awr1843-*-sim) extra+=(--calibrate) ;;
      awr1843-*) extra+=(--calibrate --calibration-from "$TRANSFER/sim") ;;
    esac
  fi
  python3 "$ROOT/bench/models/recipe_config.py" "$CONFIG" "$WORK/$1.json" "$2" "${extra[@]}"
}

# train NAME DATA TASK [INIT] [EPOCHS] [MIX]: one run into WORK/runs/NAME (skipped when finished before).
train() {
  local name=$1 data=$2 task=$3 init=${4:-} epochs=${5:-${EPOCHS:-}} mix=${6:-0}
  [ -f "$WORK/runs/$name/done" ] && return 0
  rm -rf "$WORK/runs/$name"
  config "$name" "$task" "$epochs" "$([ -n "$init" ] && echo 1 || echo 0)" "$mix"
  local extra=()
  [ -n "$init" ] && extra=(--init "$init")
  run "$R2S2" train --data "$data" --task "$task" --config "$WORK/$name.json" --out "$WORK/runs/$name" \
      --threads "$THREADS" --no-progress "${extra[@]}"
  touch "$WORK/runs/$name/done"
}

# ship NAME DATA SPLIT COMMAND [PRETRAIN_RUN]: export, evaluate on DATA's SPLIT, write the card.
ship() {
  local name=$1 data=$2 split=$3 command=$4 pre=()
  [ -n "${5:-}" ] && pre=(--pretrain-run "$5")
  [ -n "${6:-}" ] && pre+=(--device-from "$6")
  echo "+ $R2S2 export-model --model $WORK/runs/$name/best.pt --out $ROOT/models/$name.pt" | tee -a "$LOG" >&2
  local params
  params=$("$R2S2" export-model --model "$WORK/runs/$name/best.pt" --out "$ROOT/models/$name.pt" |
           sed -n 's/.*: \([0-9]*\) parameters.*/\1/p')
  rm -rf "$WORK/eval/$name"
  run "$R2S2" eval --model "$ROOT/models/$name.pt" --data "$data" --split "$split" --out "$WORK/eval/$name" \
      --images 0 --threads "$THREADS"
  run python3 "$ROOT/bench/models/card.py" --name "$name" --run "$WORK/runs/$name" --eval "$WORK/eval/$name" \
      --data "$data" --data-seed "$DATA_SEED" --command "$command" --parameters "$params" --out "$ROOT/models/$name.json" "${pre[@]}"
}

for name in $MODELS; do
  case "$name" in
    paper-16ch-*)
      task=${name#paper-16ch-}
      train "$name" "$PAPER_DATA" "$task"
      ship "$name" "$PAPER_DATA" val "RECIPE=$RECIPE MODELS=$name bash bench/models/train.sh"
      ;;
    awr1843-usrr-*)
      task=${name#awr1843-usrr-}
      train "$name-sim" "$TRANSFER/sim" "$task"
      mix=$FINETUNE_MIX_SUPERRES
      [ "$task" = sparse ] && mix=$FINETUNE_MIX_SPARSE
      train "$name" "$TRANSFER/real_train" "$task" "$WORK/runs/$name-sim/best.pt" "$FINETUNE_EPOCHS" "$mix"
      # Validated on the recording's held-out later frames (34..48), never seen in training.
      ship "$name" "$TRANSFER/real_test" all "RECIPE=$RECIPE MODELS=$name bash bench/models/train.sh" \
           "$WORK/runs/$name-sim" "$TRANSFER/sim"
      ;;
    *) echo "unknown model name $name" >&2; exit 1 ;;
  esac
done

# models/README.md: one row per card (every figure from the cards this script wrote).
python3 - "$ROOT/models" > "$ROOT/models/README.md.tmp" <<'PY'
import glob, json, os, sys
d = sys.argv[1]
print("# Pretrained models\n")
print("Written by `bash bench/models/train.sh` from the cards beside each checkpoint (do not edit by hand).")
print("Each `NAME.pt` is an r2s2 checkpoint without optimizer state (`r2s2 export-model`); `r2s2 infer`, `eval`,")
print("`resolution` and `train --init` take it, and refuse a radar whose channel layout differs from the card's.\n")
print("| model | task | radar | parameters | training (s, 2 cores) | validation | BF L1 | signal BF L1 | BF PSNR (dB) | best competitor in BF L1 |")
print("|---|---|---|---|---|---|---|---|---|---|")
def f(m, k, fmt):
    v, ci = m.get(k), m.get(k + "_ci95") or [None, None]
    if v is None:
        return "-"
    return fmt % v + ("" if None in ci else " [%s, %s]" % (fmt % ci[0], fmt % ci[1]))
for path in sorted(glob.glob(os.path.join(d, "*.json"))):
    c = json.load(open(path))
    v = c["validation"]
    m = v["methods"]["model"]
    comp = {k: x for k, x in v["methods"].items() if k not in ("model", "oracle_gated") and not x.get("extrapolates")
            or k in ("zero_fill", "burg", "plane_wave")}
    comp = {k: x for k, x in comp.items() if x.get("bf_l1") is not None}
    best = min(comp, key=lambda k: comp[k]["bf_l1"]) if comp else None
    print("| %s | %s | %s | %s | %.0f | %d frames, %s groups | %s | %s | %s | %s |" % (
        c["name"], c["task"], c["radar"]["name"], c.get("parameters", "-"), c["training"]["seconds"], v["frames"],
        v.get("groups", "?"), f(m, "bf_l1", "%.3f"), f(m, "signal_bf_l1", "%.3f"), f(m, "bf_psnr_db", "%.2f"),
        "%s %s" % (best, f(comp[best], "bf_l1", "%.3f")) if best else "-"))
PY
mv "$ROOT/models/README.md.tmp" "$ROOT/models/README.md"
ls -la "$ROOT/models"

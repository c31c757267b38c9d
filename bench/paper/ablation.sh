#!/usr/bin/env bash
# Recipe ablation on bench/paper's small dataset (docs/training.md, "Recipe and ablation"): one change at a
# time from a recipe, super-resolution 4 -> 16, each run evaluated on the held-out validation scenes with 95 %
# bootstrap intervals over scenes, and each run's two-target resolution (`r2s2 resolution`, 100 trials, 30 dB,
# both conditions, the dataset's device errors). Prints a Markdown table and, with DOCS=1 (default), writes it into
# docs/training.md between its bench/paper/ablation markers.
#
# Usage: bash bench/paper/ablation.sh [BUILD_DIR] [OUT_DIR]
#   BUILD_DIR  holds tools/r2s2 (default build); OUT_DIR default BUILD_DIR/bench-ablation
# Environment: RECIPE (default local: configs/train/RECIPE.json; its curriculum_pairs row is then the first
#   configs/train/local-curriculum.json, with local's 10 dataset epochs instead of 20, and its
#   curriculum_weak12_pairs75 row today's file with those 10 epochs), TASK (default superres),
#   THREADS (default 2), DOCS (default 1). Finished variants are reused on a rerun; the dataset is bench/paper's (made here with
#   its command when absent).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
BUILD_DIR=${1:-build}
OUT=${2:-$BUILD_DIR/bench-ablation}
R2S2="$BUILD_DIR/tools/r2s2"
[ -x "$R2S2" ] || { echo "no $R2S2: build first (bash scripts/build.sh)" >&2; exit 1; }
RECIPE=${RECIPE:-local}
TASK=${TASK:-superres}
THREADS=${THREADS:-2}
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-PASSIVE}
DATA="$BUILD_DIR/bench-paper-small/data"
mkdir -p "$OUT"
[ -f "$DATA/manifest.json" ] || DATA_ONLY=1 bash "$ROOT/bench/paper/run.sh" "$BUILD_DIR" small

# name | what changes | Python edit of the recipe dict c (add_pairs_curriculum: below, in the config writer)
VARIANTS='recipe|the recipe itself (configs/train/RECIPE.json)|pass
map_energy|+ energy terms, map reading (rd_energy = bf_energy = 1)|c["loss"]["rd_energy"] = c["loss"]["bf_energy"] = 1.0; c["loss"]["energy"] = "map"
cell_energy|+ energy terms, cell reading (rd_energy = bf_energy = 1)|c["loss"]["rd_energy"] = c["loss"]["bf_energy"] = 1.0; c["loss"]["energy"] = "cell"
rd_only|L_rd only (every beamformer term 0)|c["loss"]["bf_rec"] = c["loss"]["bf_energy"] = c["loss"]["bf_tv"] = 0.0
not_equivariant|model.equivariant false (the network outputs y directly)|c["model"]["equivariant"] = False
uniform_crops|crops placed uniformly (crop_signal_fraction 0)|c["data"]["crop_signal_fraction"] = 0.0
whole_frames|no crops: whole frames, one per sample|c["data"]["crop_range_bins"] = c["data"]["crop_doppler_bins"] = 0; c["data"]["crops_per_frame"] = 1
no_tv|no total-variation terms (rd_tv = bf_tv = 0)|c["loss"]["rd_tv"] = c["loss"]["bf_tv"] = 0.0
curriculum|+ curriculum: 3 more epochs first, on analytic plane-wave frames (curriculum.epochs 3)|c["epochs"] += 3; c["curriculum"] = {"epochs": 3}
curriculum_long|+ curriculum: 10 analytic epochs first, then the recipe (curriculum.epochs 10)|c["epochs"] += 10; c["curriculum"] = {"epochs": 10}
curriculum_pairs|+ the first curriculum of configs/train/local-curriculum.json: 200 crop-sized analytic epochs, half the locations close pairs (up to 6 dB apart), then the 10 dataset epochs with the schedule restarted and half their samples analytic|add_pairs_curriculum()
curriculum_dense|+ curriculum_pairs with denser analytic frames: 1 to 28 locations per crop-sized frame instead of 1 to 6|add_pairs_curriculum(max_clusters=28)
curriculum_weak12|+ curriculum_pairs with the second wave of each pair up to 12 dB weaker instead of 6 (pair_weaker_db_max 12)|add_pairs_curriculum(pair_weaker_db_max=12.0)
curriculum_weak12_pairs75|+ curriculum_weak12 with 3 of 4 locations close pairs instead of half (pair_fraction 0.75)|add_pairs_curriculum(pair_weaker_db_max=12.0, pair_fraction=0.75)'

while IFS='|' read -r name what edit; do
  run="$OUT/$name"
  if [ ! -f "$run/done" ]; then
    rm -rf "$run"
    mkdir -p "$run"
    python3 - "$ROOT/configs/train/$RECIPE.json" "$run/config.json" "$TASK" "$edit" <<'PY'
import json, os, sys
src, dst, task, edit = sys.argv[1:]
c = json.load(open(src))
c["task"]["name"] = task


def add_pairs_curriculum(**changes):
    """Puts the first pairs curriculum (configs/train/local-curriculum.json's, with its first pair settings:
    half the locations pairs, the second wave up to the default 6 dB weaker), with `changes`, before the
    recipe's epochs. The file has had the curriculum_weak12_pairs75 settings since commit 5ad6625."""
    pairs = json.load(open(os.path.join(os.path.dirname(src), "local-curriculum.json")))["curriculum"]
    pairs.pop("pair_weaker_db_max", None)
    pairs["pair_fraction"] = 0.5
    pairs.update(changes)
    c["epochs"] += pairs["epochs"]
    c["curriculum"] = pairs


exec(edit)
json.dump(c, open(dst, "w"), indent=2, sort_keys=True)
PY
    echo "+ $name: $what" >&2
    "$R2S2" train --data "$DATA" --task "$TASK" --config "$run/config.json" --out "$run/run" --threads "$THREADS" \
        --no-progress > "$run/train.log"
    "$R2S2" eval --model "$run/run/best.pt" --data "$DATA" --split val --out "$run/eval" --images 0 \
        --threads "$THREADS" --no-baselines > "$run/eval.log"
    touch "$run/done"
  fi
  if [ ! -f "$run/res/resolution.json" ]; then
    "$R2S2" resolution --model "$run/run/best.pt" --data "$DATA" --out "$run/res" --snr-db 30 --trials 100 \
        --threads "$THREADS" > "$run/res.log"
  fi
done <<< "$VARIANTS"

python3 - "$OUT" "$RECIPE" "$TASK" "$VARIANTS" > "$OUT/ablation.md" <<'PY'
import json, os, sys
out, recipe, task, variants = sys.argv[1:]
keys = [("bf_l1", "BF L1", "%.4f"), ("signal_bf_l1", "signal BF L1", "%.4f"), ("bf_psnr_db", "BF PSNR (dB)", "%.2f"),
        ("rd_l1", "RD L1", "%.4f"), ("noise_leak_db", "noise leak (dB)", "%.2f")]
def cell(m, k, fmt):
    v, ci = m.get(k), m.get(k + "_ci95") or [None, None]
    if v is None:
        return "-inf" if k == "noise_leak_db" else "-"
    return fmt % v + ("" if None in ci else " [%s, %s]" % (fmt % ci[0], fmt % ci[1]))
rows = [l.split("|") for l in variants.splitlines()]
ref = json.load(open(os.path.join(out, "recipe", "eval", "metrics.json")))["methods"]["model"]
def resolution(name):
    conds = json.load(open(os.path.join(out, name, "res", "resolution.json")))["conditions"]
    def deg(c):
        v = conds[c]["methods"]["model"]["min_separation_deg"]
        return "not resolved" if v is None else "%.1f" % v
    return deg("ideal"), deg("training_like")
def method_degrees(method):
    conds = json.load(open(os.path.join(out, "recipe", "res", "resolution.json")))["conditions"]
    vals = [conds[c]["methods"][method]["min_separation_deg"] for c in ("ideal", "training_like")]
    return " and ".join("not resolved" if v is None else "%.1f deg" % v for v in vals)
print("| variant | change from `%s` | %s | resolution ideal (deg) | resolution training-like (deg) | train time (s) | BF L1 vs recipe |"
      % (recipe, " | ".join(h for _, h, _ in keys)))
print("|---" * (len(keys) + 6) + "|")
for name, what, _ in rows:
    m = json.load(open(os.path.join(out, name, "eval", "metrics.json")))["methods"]["model"]
    secs = sum(json.loads(l).get("seconds", 0) for l in open(os.path.join(out, name, "run", "metrics.jsonl"))
               if '"type":"epoch"' in l or '"type": "epoch"' in l)
    a, b = ref["bf_l1_ci95"], m["bf_l1_ci95"]
    if name == "recipe":
        cmp = "-"
    else:
        cmp = ("worse" if m["bf_l1"] > ref["bf_l1"] else "better") + \
              (" (intervals overlap)" if a[0] <= b[1] and b[0] <= a[1] else " (intervals apart)")
    print("| %s | %s | %s | %s | %s | %.0f | %s |" % (name, what.replace("RECIPE", recipe), " | ".join(cell(m, k, f) for k, _, f in keys),
                                             *resolution(name), secs, cmp))
print()
print("Task `%s`, bench/paper's small dataset (data seed 1), %d validation frames in %s scenes; [lo, hi]: 95 %% "
      "bootstrap interval over scenes. The scene-to-scene spread is shared by every variant, so overlapping intervals "
      "do not rule out a consistent difference. Resolution: the smallest separation of two reflectors that the "
      "model-completed array resolves in 90 %% of 100 trials at 30 dB (docs/core.md); on the same trials the input "
      "FFT needs %s, the full 16-channel FFT %s (ideal, training-like)." % (task, json.load(open(os.path.join(out, "recipe", "eval", "metrics.json")))["frames"],
                                                  json.load(open(os.path.join(out, "recipe", "eval", "metrics.json"))).get("groups", "?"),
                                                  method_degrees("input_fft"), method_degrees("full_fft")))
PY
cat "$OUT/ablation.md"
if [ "${DOCS:-1}" = 1 ]; then
  {
    echo "<!-- bench/paper/ablation:begin (written by bench/paper/ablation.sh; do not edit by hand) -->"
    echo "Measured $(date -u +%Y-%m-%d) with \`RECIPE=$RECIPE bash bench/paper/ablation.sh\` on $(nproc) cores, threads $THREADS."
    echo
    cat "$OUT/ablation.md"
    echo "<!-- bench/paper/ablation:end -->"
  } > "$OUT/ablation.docs.md"
  python3 "$ROOT/bench/replace_block.py" "$ROOT/docs/training.md" "$OUT/ablation.docs.md" \
      "<!-- bench/paper/ablation:begin" "<!-- bench/paper/ablation:end -->"
fi

#!/usr/bin/env python3
"""The summary table of docs/results.md ("Where the models stand"): the three recipes' bench/paper runs side by
side with the best competitor and the oracle_gated headroom, per task and figure.

usage: standing.py BUILD_DIR [SCALE] [--docs DOC]
  Reads BUILD_DIR/bench-paper-SCALE{-local-curriculum,-local,}/eval/TASK/metrics.json (bench/paper/run.sh with
  RECIPE=local-curriculum, local and paper). Prints the table; with --docs, also writes it into DOC between its
  bench/paper[standing] markers (bench/replace_block.py). The best competitor is picked per figure from the
  curriculum run's evaluation (every recipe's evaluation holds the same baselines): zero-fill, gated Burg,
  plane_wave and, where they interpolate rather than extrapolate, linear and cubic.
"""
import argparse
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from tables import competitors  # noqa: E402  (the one definition of who the model must beat)

RECIPES = [("-local-curriculum", "curriculum recipe"), ("-local", "local recipe"), ("", "paper U-Net")]
LABEL = {"zero_fill": "zero-fill", "burg": "Burg", "plane_wave": "plane_wave", "linear": "linear", "cubic": "cubic"}
FIGURES = [("bf_l1", "BF L1", "%.3f", False), ("signal_bf_l1", "signal BF L1", "%.3f", False),
           ("bf_psnr_db", "BF PSNR", "%.2f", True)]
MARK = "bench/paper[standing]"


def read_json(path, hint=""):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        sys.exit(f"standing.py: {path}: {e}{hint}")


def load(path):
    methods = read_json(path, " (run bench/paper/run.sh for that recipe first)").get("methods")
    if methods is None:
        sys.exit(f"standing.py: {path}: no 'methods'")
    return methods


def cell(m, key, fmt):
    ci = m.get(key + "_ci95")
    text = fmt % m[key]
    return text if not ci or None in ci else f"{text} [{fmt % ci[0]}, {fmt % ci[1]}]"


def schedule(run_dir):
    """The run's epochs as its superres config has them: "E epochs" or "A analytic + D dataset epochs"."""
    path = os.path.join(run_dir, "configs", "superres.json")
    c = read_json(path)
    if "epochs" not in c:
        sys.exit(f"standing.py: {path}: no 'epochs'")
    analytic, total = c.get("curriculum", {}).get("epochs", 0), c["epochs"]
    return f"{analytic} analytic + {total - analytic} dataset epochs" if analytic else f"{total} epochs"


def table(build, scale):
    labels = [f"{label} ({schedule(os.path.join(build, f'bench-paper-{scale}{suffix}'))})" for suffix, label in RECIPES]
    rows = ["| task | figure | " + " | ".join(labels) +
            " | best competitor | oracle_gated (headroom) |", "|---" * (len(RECIPES) + 4) + "|"]
    for task in ("superres", "sparse", "missing"):
        runs = [load(os.path.join(build, f"bench-paper-{scale}{suffix}", "eval", task, "metrics.json"))
                for suffix, _ in RECIPES]
        base = runs[0]
        rivals = competitors(base)
        for key, label, fmt, higher_is_better in FIGURES:
            pick = max if higher_is_better else min
            best = pick(rivals, key=lambda c: base[c][key])
            models = " | ".join(("**%s**" if i == 0 else "%s") % cell(r["model"], key, fmt) for i, r in enumerate(runs))
            rows.append(f"| {task} | {label} | {models} | {LABEL[best]} {cell(base[best], key, fmt)} | "
                        f"{fmt % base['oracle_gated'][key]} |")
    return "\n".join(rows)


def main(argv):
    parser = argparse.ArgumentParser(description="The summary table of docs/results.md (bench/paper).")
    parser.add_argument("build")
    parser.add_argument("scale", nargs="?", default="small")
    parser.add_argument("--docs", metavar="DOC", help="also write the table into DOC between its markers")
    a = parser.parse_args(argv)
    docs = a.docs
    text = table(a.build, a.scale)
    print(text)
    if docs:
        block = os.path.join(a.build, "standing.docs.md")
        with open(block, "w") as f:
            f.write(f"<!-- {MARK}:begin (written by bench/paper/standing.py; do not edit by hand) -->\n{text}\n"
                    f"<!-- {MARK}:end -->\n")
        here = os.path.dirname(os.path.abspath(__file__))
        subprocess.run([sys.executable, os.path.join(here, "..", "replace_block.py"), docs, block,
                        f"<!-- {MARK}:begin", f"<!-- {MARK}:end -->"], check=True)


if __name__ == "__main__":
    main(sys.argv[1:])

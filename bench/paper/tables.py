#!/usr/bin/env python3
"""Collect bench/paper's eval/*/metrics.json and runs/*/metrics.jsonl into Markdown tables (stdout).

Usage: tables.py OUT_DIR MAX_MISSING
"""
import json
import os
import sys

out_dir, max_missing = sys.argv[1], int(sys.argv[2])
BASELINES = ["zero_fill", "linear", "cubic", "burg"]
METRICS = [("rd_l1", "RD L1", "%.4f"), ("rd_psnr_db", "RD PSNR (dB)", "%.2f"),
           ("bf_l1", "BF L1", "%.4f"), ("bf_psnr_db", "BF PSNR (dB)", "%.2f")]


def load(name):
    with open(os.path.join(out_dir, "eval", name, "metrics.json")) as f:
        return json.load(f)


def verdict(methods):
    """Does the model beat every baseline in beamformer L1 (lower) and PSNR (higher)?"""
    m = methods["model"]
    best_l1 = min(BASELINES, key=lambda b: methods[b]["bf_l1"])
    best_psnr = max(BASELINES, key=lambda b: methods[b]["bf_psnr_db"])
    l1_ok = m["bf_l1"] < methods[best_l1]["bf_l1"]
    psnr_ok = m["bf_psnr_db"] > methods[best_psnr]["bf_psnr_db"]
    return ("BF L1: %s (best baseline %s %.4f); BF PSNR: %s (best baseline %s %.2f dB)" %
            ("beats all" if l1_ok else "does NOT beat all", best_l1, methods[best_l1]["bf_l1"],
             "beats all" if psnr_ok else "does NOT beat all", best_psnr, methods[best_psnr]["bf_psnr_db"]))


def method_table(name, title):
    j = load(name)
    lines = ["#### %s (`%s`, %d validation frames)" % (title, j["task"], j["frames"]), "",
             "| method | " + " | ".join(h for _, h, _ in METRICS) + " |",
             "|---" * (len(METRICS) + 1) + "|"]
    for meth, v in j["methods"].items():
        lines.append("| %s | " % meth + " | ".join(fmt % v[k] for k, _, fmt in METRICS) + " |")
    lines += ["", "Model vs baselines: " + verdict(j["methods"]), ""]
    return lines


def training_line(run):
    path = os.path.join(out_dir, "runs", run, "metrics.jsonl")
    epochs = [json.loads(l) for l in open(path) if '"type": "epoch"' in l or '"type":"epoch"' in l]
    if not epochs:
        return "| %s | - | - | - | - |" % run
    last = epochs[-1]
    best = min(e.get("val_loss", float("inf")) for e in epochs)
    secs = sum(e.get("seconds", 0.0) for e in epochs)
    return "| %s | %d | %.4g | %.4g | %.0f |" % (run, len(epochs), last.get("train_loss", float("nan")), best, secs)


out = ["### Training runs", "",
       "| run | epochs | last train loss | best val loss | train time (s) |", "|---|---|---|---|---|"]
for run in ["superres", "superres_rd", "sparse", "sparse_rd", "missing"]:
    out.append(training_line(run))
out += ["", "Validation losses are each run's own loss, so they are not comparable across loss settings.", ""]

out += ["### Tasks (full loss L_rd + L_bf, validation split)", ""]
out += method_table("superres", "Super-resolution 4 -> 16")
out += method_table("sparse", "Sparse 4 -> 16")
out += method_table("missing", "Random missing, 1..%d channels per frame" % max_missing)

out += ["### Random missing: metrics against the number missing (validation split)", ""]
for key, head, fmt in METRICS:
    out += ["#### %s" % head, "", "| missing | model | " + " | ".join(BASELINES) + " |",
            "|---" * (len(BASELINES) + 2) + "|"]
    for k in range(1, max_missing + 1):
        v = load("missing_k%d" % k)["methods"]
        out.append("| %d | " % k + " | ".join(fmt % v[m][key] for m in ["model"] + BASELINES) + " |")
    out.append("")
wins = []
for k in range(1, max_missing + 1):
    v = load("missing_k%d" % k)["methods"]
    ok = all(v["model"]["bf_l1"] < v[b]["bf_l1"] and v["model"]["bf_psnr_db"] > v[b]["bf_psnr_db"] for b in BASELINES)
    wins.append("%d: %s" % (k, "yes" if ok else "no"))
out += ["Model beats every baseline in both BF L1 and BF PSNR, per number missing: " + ", ".join(wins), ""]

out += ["### Loss ablation (Table 1 rows, validation split)", "",
        "| task | loss | " + " | ".join(h for _, h, _ in METRICS) + " |", "|---" * (len(METRICS) + 2) + "|"]
for task in ["superres", "sparse"]:
    for run, loss in [(task + "_rd", "L_rd only"), (task, "L_rd + L_bf")]:
        v = load(run)["methods"]["model"]
        out.append("| %s | %s | " % (task, loss) + " | ".join(fmt % v[k] for k, _, fmt in METRICS) + " |")
out.append("")
print("\n".join(out))

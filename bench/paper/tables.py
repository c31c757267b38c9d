#!/usr/bin/env python3
"""Collect bench/paper's eval/*/metrics.json and runs/*/metrics.jsonl into Markdown tables (stdout).

Usage: tables.py OUT_DIR MAX_MISSING
Importable: standing.py uses competitors(); report(out_dir, max_missing) returns the tables' lines.
"""
import argparse
import json
import os
# Every figure of r2s2 eval's metrics.json (docs/training.md, "Metrics"), in its order. rd_l1 / bf_l1 are the
# paper reading of eq. 3 (ratio of norms), the one the paper's tables compare with.
METRICS = [("rd_l1", "RD L1", "%.4f"), ("bf_l1", "BF L1", "%.4f"),
           ("rd_l1_cell", "RD L1 cell", "%.4f"), ("bf_l1_cell", "BF L1 cell", "%.4f"),
           ("signal_rd_l1", "signal RD L1", "%.4f"), ("signal_bf_l1", "signal BF L1", "%.4f"),
           ("noise_leak_db", "noise leak (dB)", "%.2f"),
           ("rd_psnr_db", "RD PSNR (dB)", "%.2f"), ("bf_psnr_db", "BF PSNR (dB)", "%.2f")]
REFERENCE = "oracle_gated"  # headroom row (label on signal cells, zero elsewhere), not a competitor


def load(out_dir, name):
    with open(os.path.join(out_dir, "eval", name, "metrics.json")) as f:
        return json.load(f)


def baselines(methods):
    """Every baseline r2s2 eval wrote (all methods but the model and the reference)."""
    return [m for m in methods if m not in ("model", REFERENCE)]


def number(key, v):
    # JSON has no infinities: r2s2 eval writes a -inf noise leak (exact zeros on every noise cell) as null.
    if v is None:
        return "-inf" if key.startswith("noise_leak") else "-"
    return None


def value(key, fmt, v):
    text = number(key, v)
    return text if text is not None else fmt % v


def cell(key, fmt, m):
    """'mean [lo, hi]' with the 95 % bootstrap interval over scenes; the mean alone when there is none."""
    v, ci = m.get(key), m.get(key + "_ci95") or [None, None]
    text = value(key, fmt, v)
    if v is None or ci[0] is None or ci[1] is None:
        return text
    return "%s [%s, %s]" % (text, fmt % ci[0], fmt % ci[1])


INTERPOLATORS = ("linear", "cubic")  # the paper's interpolation baselines (bicubic for sparse and missing)


def competitors(methods):
    """The baselines the model must beat: every non-interpolating baseline (zero-fill, gated Burg, plane_wave),
    plus linear and cubic only where they interpolate (the paper never extrapolates with them)."""
    return [b for b in baselines(methods) if b not in INTERPOLATORS or not methods[b].get("extrapolates", False)]


def verdict(methods):
    """Does the model beat every competitor in beamformer L1 (paper and signal reading, lower) and PSNR (higher),
    and do the 95 % intervals not overlap?"""
    m, base = methods["model"], competitors(methods)
    parts = []
    for key, head, better in [("bf_l1", "BF L1", min), ("signal_bf_l1", "signal BF L1", min),
                              ("bf_psnr_db", "BF PSNR", max)]:
        vals = {b: methods[b][key] for b in base if methods[b].get(key) is not None}
        if m.get(key) is None or not vals:
            parts.append("%s: undefined" % head)
            continue
        best = better(vals, key=vals.get)
        ok = m[key] < vals[best] if better is min else m[key] > vals[best]
        mci, bci = m.get(key + "_ci95") or [None, None], methods[best].get(key + "_ci95") or [None, None]
        if None in mci or None in bci:
            sep = "no intervals"
        elif better is min:
            sep = "intervals apart" if mci[1] < bci[0] else "intervals overlap"
        else:
            sep = "intervals apart" if mci[0] > bci[1] else "intervals overlap"
        parts.append("%s: %s (best baseline %s %.4g; %s)" %
                     (head, "beats all" if ok else "does NOT beat all", best, vals[best], sep))
    return "; ".join(parts)


def method_table(out_dir, name, title):
    j = load(out_dir, name)
    lines = ["#### %s (`%s`, %d validation frames in %d scenes)" %
             (title, j["task"], j["frames"], j.get("groups", 0)), "",
             "| method | " + " | ".join(h for _, h, _ in METRICS) + " |",
             "|---" * (len(METRICS) + 1) + "|"]
    for meth, v in j["methods"].items():
        label = "%s (reference)" % meth if meth == REFERENCE else meth
        if v.get("extrapolates", False):
            label += " (extrapolates)"
        lines.append("| %s | " % label + " | ".join(cell(k, fmt, v) for k, _, fmt in METRICS) + " |")
    boot = j.get("bootstrap", {})
    lines += ["", "[lo, hi]: 95 %% bootstrap interval over scenes (%s resamples, seed %s)." %
              (boot.get("resamples", "?"), boot.get("seed", "?")),
              "", "Competitors: %s (linear and cubic count only where they interpolate)." %
              ", ".join(competitors(j["methods"])),
              "", "Model vs baselines: " + verdict(j["methods"]), ""]
    return lines


def training_line(out_dir, run):
    path = os.path.join(out_dir, "runs", run, "metrics.jsonl")
    epochs = [json.loads(l) for l in open(path) if '"type": "epoch"' in l or '"type":"epoch"' in l]
    if not epochs:
        return "| %s | - | - | - | - |" % run
    last = epochs[-1]
    # An epoch without validation frames, or one that was not validated, has val_loss null.
    best = min((e["val_loss"] for e in epochs if e.get("val_loss") is not None), default=float("nan"))
    secs = sum(e.get("seconds", 0.0) for e in epochs)
    return "| %s | %d | %.4g | %.4g | %.0f |" % (run, len(epochs), last.get("train_loss", float("nan")), best, secs)


def direction(a, b, key, fmt):
    """How run b's model compares with run a's in one figure, with whether their 95 % intervals overlap."""
    va, vb = a.get(key), b.get(key)
    if va is None or vb is None:
        return "undefined"
    lower_better = not key.endswith("psnr_db")
    better = vb < va if lower_better else vb > va
    ca, cb = a.get(key + "_ci95") or [None, None], b.get(key + "_ci95") or [None, None]
    if None in ca or None in cb:
        sep = "no intervals"
    else:
        sep = "intervals overlap" if ca[0] <= cb[1] and cb[0] <= ca[1] else "intervals apart"
    return "%s (%s -> %s; %s)" % ("better" if better else "worse", fmt % va, fmt % vb, sep)


RUNS = ["superres", "superres_rd", "superres_cell", "sparse", "sparse_rd", "sparse_cell", "missing"]  # run.sh's
ABLATIONS = [("_rd", "L_rd only", "", "L_rd + L_bf"), ("_cell", "cell energy", "", "map energy")]


def report(out_dir, max_missing):
    """Every table of bench/paper's results.md, as lines."""
    out = ["### Training runs", "",
           "| run | epochs | last train loss | best val loss | train time (s) |", "|---|---|---|---|---|"]
    runs = [r for r in RUNS if os.path.isdir(os.path.join(out_dir, "runs", r))]
    for run in runs:
        out.append(training_line(out_dir, run))
    out += ["", "Validation losses are each run's own loss, so they are not comparable across loss settings.", ""]

    out += ["### Tasks (full loss L_rd + L_bf, validation split)", ""]
    out += method_table(out_dir, "superres", "Super-resolution 4 -> 16")
    out += method_table(out_dir, "sparse", "Sparse 4 -> 16")
    out += method_table(out_dir, "missing", "Random missing, 1..%d channels per frame" % max_missing)

    out += ["### Random missing: metrics against the number missing (validation split)", ""]
    for key, head, fmt in METRICS:
        first = load(out_dir, "missing_k1")["methods"]
        cols = ["model"] + baselines(first) + ([REFERENCE] if REFERENCE in first else [])
        out += ["#### %s" % head, "", "| missing | " + " | ".join(cols) + " |", "|---" * (len(cols) + 1) + "|"]
        for k in range(1, max_missing + 1):
            v = load(out_dir, "missing_k%d" % k)["methods"]
            out.append("| %d | " % k + " | ".join(cell(key, fmt, v[m]) for m in cols) + " |")
        out.append("")
    wins = []
    for k in range(1, max_missing + 1):
        v = load(out_dir, "missing_k%d" % k)["methods"]
        ok = all(v["model"]["bf_l1"] < v[b]["bf_l1"] and v["model"]["bf_psnr_db"] > v[b]["bf_psnr_db"]
                 for b in competitors(v))
        wins.append("%d: %s" % (k, "yes" if ok else "no"))
    out += ["Model beats every competitor in both BF L1 (paper reading) and BF PSNR, per number missing: " +
            ", ".join(wins), ""]

    out += ["### Loss ablation (Table 1 rows, validation split)", "",
            "| task | loss | " + " | ".join(h for _, h, _ in METRICS) + " |", "|---" * (len(METRICS) + 2) + "|"]
    for task in ["superres", "sparse"]:
        for run, loss in [(task + "_rd", "L_rd only"), (task + "_cell", "L_rd + L_bf, cell energy"),
                          (task, "L_rd + L_bf" + (", map energy" if task + "_cell" in runs else ""))]:
            if run not in runs:
                continue
            v = load(out_dir, run)["methods"]["model"]
            out.append("| %s | %s | " % (task, loss) + " | ".join(cell(k, fmt, v) for k, _, fmt in METRICS) + " |")
    out += ["", "Direction of each change (from the first setting to the second, model rows):", ""]
    for task in ["superres", "sparse"]:
        for a_sfx, a_name, b_sfx, b_name in ABLATIONS:
            if task + a_sfx not in runs:
                continue
            a, b = load(out_dir, task + a_sfx)["methods"]["model"], load(out_dir, task + b_sfx)["methods"]["model"]
            out.append("- %s, %s -> %s: " % (task, a_name, b_name) + "; ".join(
                "%s %s" % (head, direction(a, b, key, fmt)) for key, head, fmt in METRICS
                if key in ("bf_l1", "signal_bf_l1", "bf_psnr_db")))
    out.append("")
    return out


def main():
    parser = argparse.ArgumentParser(description="bench/paper's tables (Markdown, stdout).")
    parser.add_argument("out_dir", help="bench/paper's output directory (eval/, runs/)")
    parser.add_argument("max_missing", type=int, help="largest number of missing channels evaluated")
    a = parser.parse_args()
    print("\n".join(report(a.out_dir, a.max_missing)))


if __name__ == "__main__":
    main()

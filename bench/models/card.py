#!/usr/bin/env python3
"""Writes the JSON card of one shipped model (models/NAME.json) from its training run and evaluation.

usage: card.py --name NAME --run RUN_DIR --eval EVAL_DIR --data DATASET --command "..." --data-seed N
               --out models/NAME.json [--note TEXT]

The card holds: the exact command that trained it, its data seed and the commit, the training time on this
machine (sum of the epochs' wall times), the validation metrics with their 95 % intervals (r2s2 eval's
metrics.json, every method), the radar config it expects (the dataset's), and the training config.
"""
import argparse
import json
import os
import platform
import subprocess
import tempfile


def main():
    p = argparse.ArgumentParser()
    for k in ("--name", "--run", "--eval", "--data", "--command", "--out"):
        p.add_argument(k, required=True)
    p.add_argument("--data-seed", type=int, required=True)
    p.add_argument("--note", default="")
    p.add_argument("--parameters", type=int, default=0, help="trainable parameters of the model")
    p.add_argument("--device-from", default="", help="dataset whose provenance.device (the channel errors the "
                   "model learned) the card records; default: --data's")
    p.add_argument("--pretrain-run", default="", help="run the model was fine-tuned from (its time counts too)")
    a = p.parse_args()
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    commit = subprocess.run(["git", "-C", root, "rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    # models/ is this script's own output: rewriting it while the models train does not make the code dirty.
    dirty = subprocess.run(["git", "-C", root, "status", "--porcelain", "--untracked-files=no", "--", ".",
                            ":(exclude)models"],
                           capture_output=True, text=True).stdout.strip() != ""
    def run_time(run):
        seconds, epochs = 0.0, 0
        with open(os.path.join(run, "metrics.jsonl")) as f:
            for line in f:
                r = json.loads(line)
                if r.get("type") == "epoch":
                    seconds += r["seconds"]
                    epochs += 1
        return seconds, epochs

    seconds, epochs = run_time(a.run)
    pre_seconds, pre_epochs = run_time(a.pretrain_run) if a.pretrain_run else (0.0, 0)
    metrics = json.load(open(os.path.join(a.eval, "metrics.json")))
    manifest = json.load(open(os.path.join(a.data, "manifest.json")))
    card = {
        "name": a.name,
        "checkpoint": a.name + ".pt",
        "task": metrics.get("task"),
        "parameters": a.parameters,
        "command": a.command,
        "data_seed": a.data_seed,
        "commit": commit + ("-dirty" if dirty else ""),
        "training": {"epochs": epochs, "seconds": round(seconds + pre_seconds, 1),
                     "pretrain_epochs": pre_epochs, "pretrain_seconds": round(pre_seconds, 1),
                     "machine": f"{os.cpu_count()} cores, {platform.processor() or platform.machine()}"},
        "config": json.load(open(os.path.join(a.run, "config.json"))),
        "validation": metrics,
        "radar": manifest["radar"],
    }
    dev_manifest = json.load(open(os.path.join(a.device_from, "manifest.json"))) if a.device_from else manifest
    device = dev_manifest.get("provenance", {}).get("device")
    if device:
        card["device"] = device  # per virtual channel gains (dB) and phases (deg) of the data it learned from
    if a.note:
        card["note"] = a.note
    out_dir = os.path.dirname(os.path.abspath(a.out))
    fd, tmp = tempfile.mkstemp(dir=out_dir, prefix=".card.", suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        json.dump(card, f, indent=2)
        f.write("\n")
    os.chmod(tmp, 0o644)  # mkstemp makes it private; a card is a public file
    os.replace(tmp, a.out)  # atomic


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Writes a training config from a recipe: the task (and epochs, seed) set, and for a fine-tuning run the
recipe's analytic curriculum turned into what a run from a pretrained model needs.

usage: recipe_config.py RECIPE.json OUT.json TASK [--epochs N] [--seed S] [--finetune [--mix F --device-from DIR]]
                        [--calibrate [--calibration-from DIR]]
  --finetune  no analytic epochs: without --mix (or with 0) no analytic frames at all; with --mix F > 0 the
              recipe's analytic frames as that share of each epoch's samples, carrying DIR's device errors
              (curriculum.device_from: a recording records none, its fitted simulation does).
  --calibrate the array calibrated with the device errors of the dataset (data.calibrate), or of DIR's
              (data.calibration_from: a recording takes its fitted simulation's).
Used by bench/models/train.sh and bench/models/finetune_mix.sh, so their fine-tunes are the same runs."""
import argparse
import json

p = argparse.ArgumentParser(usage=__doc__)
p.add_argument("recipe")
p.add_argument("out")
p.add_argument("task")
p.add_argument("--epochs", type=int)
p.add_argument("--seed", type=int)
p.add_argument("--finetune", action="store_true")
p.add_argument("--mix", type=float, default=0.0)
p.add_argument("--device-from")
p.add_argument("--calibrate", action="store_true")
p.add_argument("--calibration-from")
a = p.parse_args()
if a.mix > 0 and not (a.finetune and a.device_from):
    p.error("--mix needs --finetune and --device-from")
if a.calibration_from and not a.calibrate:
    p.error("--calibration-from needs --calibrate")
c = json.load(open(a.recipe))
c["task"]["name"] = a.task
if a.finetune and a.mix > 0:
    cur = c["curriculum"]
    cur["epochs"] = 0
    cur["mix_fraction"] = a.mix
    cur["device_from"] = a.device_from
    cur.pop("restart_lr", None)
elif a.finetune:
    c.pop("curriculum", None)
if a.epochs:
    c["epochs"] = a.epochs
if a.seed is not None:
    c["seed"] = a.seed
if a.calibrate:
    c["data"]["calibrate"] = True
    if a.calibration_from:
        c["data"]["calibration_from"] = a.calibration_from
json.dump(c, open(a.out, "w"), indent=2, sort_keys=True)

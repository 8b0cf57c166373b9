#!/usr/bin/env python3
"""Mean length of the actor's update direction (metrics.csv's `grad_norm`, before Adam) over
windows of iterations, per ZOAC run, beside the length a random combination of the segments'
perturbations would have (docs/results.md, "A floor under the normalizer's std").

    python3 tools/grad_norms.py RUN_DIR...
    python3 tools/grad_norms.py --steps RUN_DIR...

With z-scored advantages (sum of squares = the number of segments S) and perturbations
eps ~ N(0, I_d), the direction sum_i A_i eps_i / (S sigma) has an expected squared length of
d / (S sigma^2) when the advantages do not depend on the perturbations: the "noise" column. S is
taken as n * H (workers * segments) from the config in the run's checkpoint.json (an
iteration's count differs from it where episodes end within a segment), d as the length of its
theta. Prints a Markdown table: the run, its best evaluation in metrics.csv, the noise length
and the mean grad_norm over iterations 1-50, 51-200, 201-600 and 601 to the end.

With --steps (runs whose metrics.csv has the step_norm and theta_norm columns, from the
thirty-eighth session on): the same windows of the step Adam applied, as a fraction of
lr * sqrt(d), the step of a direction that holds on every coordinate; a direction of pure
noise, independent from one iteration to the next, gives sqrt((1 - beta1) / (1 + beta1)) of it
(0.229 for beta1 = 0.9: the "noise" column), since Adam's first moment averages it over about
2 / (1 - beta1) iterations and its second moment is its variance. Then |theta| at the end of
each window. Standard library only.
"""
import csv
import json
import math
import os
import sys

WINDOWS = ((0, 50), (50, 200), (200, 600), (600, None))


def steps(dirs):
    print("| run | best evaluation | noise | 1–50 | 51–200 | 201–600 | 601– | \\|θ\\| at 50 | 200 | 600 | end |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for d in dirs:
        with open(os.path.join(d, "checkpoint.json")) as f:
            ckpt = json.load(f)
        adam = ckpt["config"]["algorithm"]["actor"]
        full = adam["lr"] * math.sqrt(len(ckpt["theta"]))
        noise = math.sqrt((1 - adam["beta1"]) / (1 + adam["beta1"]))
        with open(os.path.join(d, "metrics.csv")) as f:
            rows = list(csv.DictReader(f))
        step = [float(r["step_norm"]) / full for r in rows]
        theta = [float(r["theta_norm"]) for r in rows]
        best = max(float(r["eval_return"]) for r in rows if r["eval_return"])
        cells = [f"{sum(step[a:b]) / len(step[a:b]):.3f}" for a, b in WINDOWS]
        ends = [f"{theta[min(b, len(theta)) - 1]:.2f}" for b in (50, 200, 600, len(theta))]
        print(f"| {os.path.basename(d.rstrip('/'))} | {best:.1f} | {noise:.3f} | " + " | ".join(cells + ends) + " |")


def main(dirs):
    print("| run | best evaluation | noise | 1–50 | 51–200 | 201–600 | 601– |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for d in dirs:
        with open(os.path.join(d, "checkpoint.json")) as f:
            ckpt = json.load(f)
        z = ckpt["config"]["algorithm"]
        noise = math.sqrt(len(ckpt["theta"]) / (z["workers"] * z["segments"] * z["sigma"] ** 2))
        with open(os.path.join(d, "metrics.csv")) as f:
            rows = list(csv.DictReader(f))
        g = [float(r["grad_norm"]) for r in rows]
        best = max(float(r["eval_return"]) for r in rows if r["eval_return"])
        cells = [f"{sum(g[a:b]) / len(g[a:b]):.2f}" for a, b in WINDOWS]
        print(f"| {os.path.basename(d.rstrip('/'))} | {best:.1f} | {noise:.2f} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    if sys.argv[1:2] == ["--steps"]:
        steps(sys.argv[2:])
    else:
        main(sys.argv[1:])

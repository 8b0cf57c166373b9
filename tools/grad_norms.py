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


def load(d):
    """(the config's algorithm settings, the length d of theta, metrics.csv's rows, the best
    evaluation in them) of run directory `d`."""
    with open(os.path.join(d, "checkpoint.json")) as f:
        ckpt = json.load(f)
    with open(os.path.join(d, "metrics.csv")) as f:
        rows = list(csv.DictReader(f))
    best = max(float(r["eval_return"]) for r in rows if r["eval_return"])
    return ckpt["config"]["algorithm"], len(ckpt["theta"]), rows, best


def windows(xs, digits):
    return [f"{sum(xs[a:b]) / len(xs[a:b]):.{digits}f}" for a, b in WINDOWS]


def line(d, best, noise, cells):
    return f"| {os.path.basename(d.rstrip('/'))} | {best:.1f} | {noise} | " + " | ".join(cells) + " |"


def steps(dirs):
    print("| run | best evaluation | noise | 1–50 | 51–200 | 201–600 | 601– | \\|θ\\| at 50 | 200 | 600 | end |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for d in dirs:
        z, dim, rows, best = load(d)
        full = z["actor"]["lr"] * math.sqrt(dim)
        noise = math.sqrt((1 - z["actor"]["beta1"]) / (1 + z["actor"]["beta1"]))
        step = [float(r["step_norm"]) / full for r in rows]
        theta = [float(r["theta_norm"]) for r in rows]
        ends = [f"{theta[min(b, len(theta)) - 1]:.2f}" for b in (50, 200, 600, len(theta))]
        print(line(d, best, f"{noise:.3f}", windows(step, 3) + ends))


def main(dirs):
    print("| run | best evaluation | noise | 1–50 | 51–200 | 201–600 | 601– |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for d in dirs:
        z, dim, rows, best = load(d)
        noise = math.sqrt(dim / (z["workers"] * z["segments"] * z["sigma"] ** 2))
        print(line(d, best, f"{noise:.2f}", windows([float(r["grad_norm"]) for r in rows], 2)))


if __name__ == "__main__":
    if sys.argv[1:2] == ["--steps"]:
        steps(sys.argv[2:])
    else:
        main(sys.argv[1:])

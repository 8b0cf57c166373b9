#!/usr/bin/env python3
"""Mean length of the actor's update direction (metrics.csv's `grad_norm`, before Adam) over
windows of iterations, per ZOAC run, beside the length a random combination of the segments'
perturbations would have (docs/results.md, "A floor under the normalizer's std").

    python3 tools/grad_norms.py RUN_DIR...

With z-scored advantages (sum of squares = the number of segments S) and perturbations
eps ~ N(0, I_d), the direction sum_i A_i eps_i / (S sigma) has an expected squared length of
d / (S sigma^2) when the advantages do not depend on the perturbations: the "noise" column. S is
taken as n * H (workers * segments) from the config in the run's checkpoint.json (an
iteration's count differs from it where episodes end within a segment), d as the length of its
theta. Prints a Markdown table: the run, its best evaluation in metrics.csv, the noise length
and the mean grad_norm over iterations 1-50, 51-200, 201-600 and 601 to the end. Standard
library only.
"""
import csv
import json
import math
import os
import sys

WINDOWS = ((0, 50), (50, 200), (200, 600), (600, None))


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
    main(sys.argv[1:])

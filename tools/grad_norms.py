#!/usr/bin/env python3
"""Mean length of the actor's update direction (metrics.csv's `grad_norm`, before Adam) over
windows of iterations, per ZOAC run, beside the length a random combination of the segments'
perturbations would have (docs/results.md, "A floor under the normalizer's std").

    python3 tools/grad_norms.py RUN_DIR...

With z-scored advantages (sum of squares = the number of segments S) and perturbations
eps ~ N(0, I_d), the direction sum_i A_i eps_i / (S sigma) has an expected squared length of
d / (S sigma^2) when the advantages do not depend on the perturbations: the "noise" column. S is
taken as n * H from the run's config.toml (an iteration's count differs from it where
episodes end within a segment), d as the length of theta in the run's checkpoint.json. Prints a Markdown table: the run, its best
evaluation, the noise length and the mean grad_norm over iterations 1-50, 51-200, 201-600 and
601 to the end. Standard library only.
"""
import csv
import json
import math
import os
import re
import sys

WINDOWS = ((0, 50), (50, 200), (200, 600), (600, None))


def config_value(text, key):
    m = re.search(rf"^{key}\s*=\s*([0-9.eE+-]+)", text, re.M)
    if m is None:
        raise SystemExit(f"config.toml has no {key}")
    return float(m.group(1))


def main(dirs):
    print("| run | best evaluation | noise | 1–50 | 51–200 | 201–600 | 601– |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for d in dirs:
        cfg = open(os.path.join(d, "config.toml")).read()
        rows = list(csv.DictReader(open(os.path.join(d, "metrics.csv"))))
        g = [float(r["grad_norm"]) for r in rows]
        evals = [float(r["eval_return"]) for r in rows if r["eval_return"]]
        s = config_value(cfg, "workers") * config_value(cfg, "segments")
        sigma = config_value(cfg, "sigma")
        dim = theta_len(d)
        noise = math.sqrt(dim / (s * sigma * sigma))
        cells = [f"{sum(g[a:b]) / len(g[a:b]):.2f}" for a, b in WINDOWS]
        print(f"| {os.path.basename(d.rstrip('/'))} | {max(evals):.1f} | {noise:.2f} | " + " | ".join(cells) + " |")


def theta_len(d):
    with open(os.path.join(d, "checkpoint.json")) as f:
        return len(json.load(f)["theta"])


if __name__ == "__main__":
    main(sys.argv[1:])

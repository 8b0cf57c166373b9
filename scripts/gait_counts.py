#!/usr/bin/env python3
"""Hopper-v5, ZOAC (linear): how many seeds of each setting never learn to hop, and when the
others begin to (docs/results.md, "A floor under the normalizer's std").

    python3 scripts/gait_counts.py [--seeds N] [--steps S]

For each setting of scripts/check_results.py's hopper_settings with all of seeds 0..N-1
committed (N = 20 by default): the seeds whose best evaluation within S env steps (2e6) is
below 1100 (a run that stands still scores 1000-1050: the survival bonus of 1 per step over
1000 steps) and below 2000, and the env steps of each other run's first evaluation above
1500 (median and range). Prints a Markdown table. Standard library only.
"""
import argparse
import csv
import os
import statistics
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from check_results import hopper_settings, seed_of  # noqa: E402
from summarize_runs import csv_best  # noqa: E402


def first_above(path, bar, limit):
    """Env steps of the first evaluation above `bar` within `limit` steps, or None."""
    with open(path) as f:
        for row in csv.DictReader(f):
            s = int(row["env_steps"])
            if s > limit:
                return None
            if float(row["eval_return"]) > bar:
                return s
    return None


# hopper_settings' keys, as the table names them.
LABELS = {"default": "the default (Table 3)", "n8N10H16": "n = 8, N = 10", "aaf": "advantages after the fit",
          "n8N10H16-aaf": "both", "n8N10H16-aafd": "both, step one iteration late",
          "minstd005": "the default, std floor 0.05", "n8N10H16-aaf-minstd005": "both, std floor 0.05",
          "n8N10H16-minstd005": "n = 8, N = 10, std floor 0.05"}


def table(root, seeds, steps=2_000_000):
    """The Markdown table's lines for seeds 0..seeds-1 (see the module's doc)."""
    lines = [f"| setting (seeds 0–{seeds - 1}) | best < 1100 | best < 2000 | first evaluation > 1500: median, range (k steps) |",
             "|---|---|---|---|"]
    for key, files in hopper_settings(root, range(seeds)):
        if len(files) < seeds or not all(os.path.isfile(f) for f in files):
            continue
        best = {seed_of(f): csv_best(f, steps) for f in files}
        low = sorted(k for k, b in best.items() if b < 1100)
        mid = sorted(k for k, b in best.items() if b < 2000)
        t = [first_above(f, 1500, steps) for f in files]
        t = [x for x in t if x is not None]
        span = f"{statistics.median(t) / 1000:.0f}, {min(t) / 1000:.0f}–{max(t) / 1000:.0f}" if t else "none"
        lines.append(f"| {LABELS[key]} | {listed(low)} | {listed(mid)} | {span} |")
    return lines


def listed(seeds):
    return f"{len(seeds)} ({', '.join(map(str, seeds))})" if seeds else "0"


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seeds", type=int, default=20)
    p.add_argument("--steps", type=int, default=2_000_000)
    a = p.parse_args()
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "docs", "results")
    print("\n".join(table(root, a.seeds, a.steps)))


if __name__ == "__main__":
    main()

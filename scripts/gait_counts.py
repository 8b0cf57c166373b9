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
from check_results import HOPPER_LABELS, hopper_settings, seed_of  # noqa: E402


def evaluations(path, limit):
    """(env steps, evaluation return) of a committed evaluation CSV's rows within `limit` steps."""
    with open(path) as f:
        return [(int(r["env_steps"]), float(r["eval_return"])) for r in csv.DictReader(f)
                if r["eval_return"] and int(r["env_steps"]) <= limit]


def table(root, seeds, steps=2_000_000):
    """The Markdown table's lines for seeds 0..seeds-1 (see the module's doc)."""
    lines = [f"| setting (seeds 0–{seeds - 1}) | best < 1100 | best < 2000 | first evaluation > 1500: median, range (k steps) |",
             "|---|---|---|---|"]
    for key, files in hopper_settings(root, range(seeds)):
        if len(files) < seeds or not all(os.path.isfile(f) for f in files):
            continue
        evals = {seed_of(f): evaluations(f, steps) for f in files}
        best = {k: max(r for _, r in e) for k, e in evals.items()}
        low = sorted(k for k, b in best.items() if b < 1100)
        mid = sorted(k for k, b in best.items() if b < 2000)
        # The first evaluation above 1500 of each run that has one.
        t = [next(s for s, r in e if r > 1500) for e in evals.values() if any(r > 1500 for _, r in e)]
        span = f"{statistics.median(t) / 1000:.0f}, {min(t) / 1000:.0f}–{max(t) / 1000:.0f}" if t else "none"
        lines.append(f"| {HOPPER_LABELS[key]} | {listed(low)} | {listed(mid)} | {span} |")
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

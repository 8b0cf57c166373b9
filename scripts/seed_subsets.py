#!/usr/bin/env python3
"""How often a set of k seeds would meet a bar: each run's best evaluation return (the largest
`eval_return` of its committed evaluation rows, only those at env_steps <= N with --steps N, the
budget rule of Table 1), their mean and sample std, and the share of
all k-seed subsets whose mean reaches BAR; then a percentile bootstrap of the mean over all the
runs (resampled with replacement, a fixed seed) and its 95 % interval.

    python3 scripts/seed_subsets.py --k 5 --bar 3300 --steps 2000000 docs/results/table1/zoac-linear-hopper-seed*.csv ...

Used in docs/results.md to compare the paper's 5-seed figures with ours over more seeds.
Standard library only.
"""
import argparse
import itertools
import os
import random
import statistics

from summarize_runs import csv_best


def best(path, limit=None):
    """The largest evaluation return of a committed CSV, within `limit` env steps if given."""
    v = csv_best(path, limit)
    if v is None:
        raise SystemExit(f"{path}: no evaluation" + (f" within {limit} env steps" if limit else ""))
    return v


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--k", type=int, default=5)
    ap.add_argument("--bar", type=float, required=True)
    ap.add_argument("--steps", type=int, default=None,
                    help="only evaluations at env_steps <= STEPS count (the step budget)")
    ap.add_argument("--resamples", type=int, default=20000,
                    help="bootstrap resamples of the mean (0: none)")
    ap.add_argument("csvs", nargs="+")
    a = ap.parse_args()
    vals = [best(p, a.steps) for p in a.csvs]
    for p, v in zip(a.csvs, vals):
        print(f"{os.path.basename(p)}: {v:.2f}")
    n = len(vals)
    if n < max(a.k, 2):
        raise SystemExit(f"need at least {max(a.k, 2)} runs, got {n}")
    means = [sum(c) / a.k for c in itertools.combinations(vals, a.k)]
    hit = sum(m >= a.bar for m in means)
    print(f"{n} runs: mean {statistics.mean(vals):.2f} ± {statistics.stdev(vals):.2f}; "
          f"{hit} of {len(means)} sets of {a.k} seeds ({100 * hit / len(means):.1f} %) have a mean ≥ {a.bar:g}")
    if a.resamples > 0:
        rng = random.Random(0)
        boot = sorted(statistics.mean(rng.choices(vals, k=n)) for _ in range(a.resamples))
        lo, hi = boot[int(0.025 * a.resamples)], boot[int(0.975 * a.resamples) - 1]
        above = sum(m >= a.bar for m in boot)
        print(f"bootstrap of the mean over the {n} runs ({a.resamples} resamples): 95 % interval "
              f"[{lo:.2f}, {hi:.2f}]; {100 * above / a.resamples:.1f} % of the resampled means ≥ {a.bar:g}")


if __name__ == "__main__":
    main()

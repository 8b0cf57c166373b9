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


def subsets(vals, k, bar, resamples):
    """Over the runs' best returns `vals`: their mean and std, how many of the sets of k have a
    mean >= bar (hit of sets), and with resamples > 0 the percentile bootstrap (fixed seed 0,
    resampling the sorted values) of the mean: its 95 % interval (lo, hi) and how many resampled means reach the bar (above)."""
    n = len(vals)
    if n < max(k, 2):
        raise SystemExit(f"need at least {max(k, 2)} runs, got {n}")
    means = [sum(c) / k for c in itertools.combinations(vals, k)]
    r = {"n": n, "mean": statistics.mean(vals), "std": statistics.stdev(vals),
         "hit": sum(m >= bar for m in means), "sets": len(means)}
    if resamples > 0:
        # Resampled from the sorted values, so the interval does not depend on the order in
        # which the runs are listed.
        rng, pool = random.Random(0), sorted(vals)
        boot = sorted(statistics.mean(rng.choices(pool, k=n)) for _ in range(resamples))
        r["lo"], r["hi"] = boot[int(0.025 * resamples)], boot[int(0.975 * resamples) - 1]
        r["above"] = sum(m >= bar for m in boot)
    return r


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
    r = subsets(vals, a.k, a.bar, a.resamples)
    print(f"{r['n']} runs: mean {r['mean']:.2f} ± {r['std']:.2f}; "
          f"{r['hit']} of {r['sets']} sets of {a.k} seeds ({100 * r['hit'] / r['sets']:.1f} %) have a mean ≥ {a.bar:g}")
    if a.resamples > 0:
        print(f"bootstrap of the mean over the {r['n']} runs ({a.resamples} resamples): 95 % interval "
              f"[{r['lo']:.2f}, {r['hi']:.2f}]; {100 * r['above'] / a.resamples:.1f} % of the resampled means ≥ {a.bar:g}")

if __name__ == "__main__":
    main()

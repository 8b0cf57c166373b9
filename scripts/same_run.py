#!/usr/bin/env python3
"""Whether two `zoac train` output directories hold the same run, timing aside.

    scripts/same_run.py RUN_A RUN_B [RUN_A2 RUN_B2 ...]

Compares `metrics.csv` row by row and `checkpoint.json` (θ, Adam moments, critic weights and
its Adam state, normalizer, workers' episodes), `policy_final.json`, `policy_best.json` and
`summary.json` value by value, leaving out only what measures time (columns and keys whose
names contain `wall`, `time`, `per_s` or `elapsed`). Prints one line per pair; the exit
status is 1 if any pair differs. Used to check that a speed change leaves results alone
(docs/performance.md).
"""
import csv
import json
import os
import sys

TIMING = ("wall", "time", "per_s", "elapsed")


def untimed(obj):
    if isinstance(obj, dict):
        return {k: untimed(v) for k, v in obj.items() if not any(t in k for t in TIMING)}
    if isinstance(obj, list):
        return [untimed(v) for v in obj]
    return obj


def metrics(run):
    with open(os.path.join(run, "metrics.csv"), newline="") as f:
        return [untimed(row) for row in csv.DictReader(f)]


def compare(a, b):
    diffs = []
    ma, mb = metrics(a), metrics(b)
    if ma != mb:
        diffs.append("metrics.csv")
    for name in ("checkpoint.json", "policy_final.json", "policy_best.json", "summary.json"):
        pa, pb = os.path.join(a, name), os.path.join(b, name)
        if os.path.exists(pa) != os.path.exists(pb):
            diffs.append(name + " (only in one)")
        elif os.path.exists(pa):
            with open(pa) as fa, open(pb) as fb:
                if untimed(json.load(fa)) != untimed(json.load(fb)):
                    diffs.append(name)
    return len(ma), diffs


def main(args):
    if len(args) < 2 or len(args) % 2:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    status = 0
    for a, b in zip(args[::2], args[1::2]):
        rows, diffs = compare(a, b)
        if diffs:
            status = 1
            print(f"{a} vs {b}: DIFFER in {', '.join(diffs)} ({rows} iterations)")
        else:
            print(f"{a} vs {b}: same ({rows} iterations)")
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

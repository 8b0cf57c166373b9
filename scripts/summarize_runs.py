#!/usr/bin/env python3
"""Best and final evaluation return of run directories, optionally within a step budget.

    python3 scripts/summarize_runs.py [--steps N] [--csv OUT_DIR] RUN_DIR...

For each run: the maximum eval_return in metrics.csv over rows with env_steps <= N (all rows
without --steps), and the last evaluated return. Prints a Markdown table; with --csv, copies each run's evaluation rows
(iteration, env_steps, wall_time_s, eval_return) to OUT_DIR/<run>.csv. Standard library only.
"""
import csv, os, sys

args = sys.argv[1:]
limit = None
if args[:1] == ["--steps"]:
    limit, args = float(args[1]), args[2:]
out = None
if args[:1] == ["--csv"]:
    out, args = args[1], args[2:]
    os.makedirs(out, exist_ok=True)
print("| run | best eval return | last eval return | env steps |")
print("|---|---:|---:|---:|")
for d in args:
    best, last, steps = None, None, 0
    rows = []
    with open(os.path.join(d, "metrics.csv")) as f:
        for row in csv.DictReader(f):
            s = int(row["env_steps"])
            if limit is not None and s > limit:
                break
            steps = s
            if row["eval_return"]:
                rows.append([row["iteration"], row["env_steps"], row["wall_time_s"], row["eval_return"]])
                r = float(row["eval_return"])
                last = r
                best = r if best is None else max(best, r)
    if out:
        with open(os.path.join(out, os.path.basename(d.rstrip("/")) + ".csv"), "w", newline="") as g:
            w = csv.writer(g)
            w.writerow(["iteration", "env_steps", "wall_time_s", "eval_return"])
            w.writerows(rows)
    fmt = lambda x: "—" if x is None else f"{x:.1f}"
    print(f"| {os.path.basename(d.rstrip('/'))} | {fmt(best)} | {fmt(last)} | {steps} |")

#!/usr/bin/env python3
"""The critic's bias (the paper's Fig. 6) from ZOAC runs' metrics.csv.

    python3 scripts/summarize_fig6.py [RUNS_DIR]   (default runs/table1-bias)

RUNS_DIR holds zoac-<linear|neural>-<task>-seed<k>/ run directories (scripts/table1.sh with
TABLE1_DIR). Per task and policy, over its seeds: the mean `value_bias` at the evaluation
nearest 10 %, 50 % and 100 % of the longest run (the mean `value_pi` there in brackets), the
share of all evaluations with a negative bias, and the mean of value_bias / value_pi over the
evaluations in the second half of training. Prints Markdown table rows. Standard library only.
"""
import csv, glob, statistics, sys

root = sys.argv[1] if len(sys.argv) > 1 else "runs/table1-bias"
for task in ["idp", "hopper", "halfcheetah", "ant"]:
    for pol in ["linear", "neural"]:
        runs = sorted(glob.glob(f"{root}/zoac-{pol}-{task}-seed*"))
        per = []
        for r in runs:
            with open(f"{r}/metrics.csv") as f:
                rows = [x for x in csv.DictReader(f) if x.get("value_bias")]
            if rows:
                per.append([(int(x["env_steps"]), float(x["value_bias"]), float(x["value_pi"]))
                            for x in rows])
        if not per:
            continue
        budget = max(p[-1][0] for p in per)

        def at(frac):
            near = [min(p, key=lambda q: abs(q[0] - frac * budget)) for p in per]
            return (statistics.mean(q[1] for q in near), statistics.mean(q[2] for q in near))

        evals = [q for p in per for q in p]
        negative = sum(q[1] < 0 for q in evals) / len(evals)
        rel = [q[1] / q[2] for q in evals if q[0] > budget / 2 and q[2] > 0]
        cells = " | ".join("%.1f (%.1f)" % at(f) for f in (0.1, 0.5, 1.0))
        print(f"| {task} | {pol} | {len(per)} | {cells} | {100 * negative:.0f} % | "
              f"{100 * statistics.mean(rel):+.1f} % |")
